// Learned weights in words a fleet manager can act on, per rule, in physical units.
//
// A weight is seconds of travel per unit of the constraint's feature (ConstraintInfo.unit:
// "s per s of violation", "s per m of violation" or "s per violating edge"): a robot breaks
// the rule only when that saves more time than the weight times the violation. A penalty at its
// upper bound is "hard" (the number is a bound, never shown). The result of a session comes
// worded by the server (GET /sessions/{id}/revised-spec); these words serve the version diff.

import { fmt } from "./dom.js";

export const ACTION = { enter: "entering it", speeding: "speeding in it", against: "driving against its direction", follow: "following its direction" };

// "per second spent breaking it", from the unit string of ConstraintInfo.
export function perUnit(unit) {
  if (/per s\b/.test(unit)) return "per second spent breaking it";
  if (/per m\b/.test(unit)) return "per metre driven breaking it";
  if (/edge/.test(unit)) return "per lattice edge that breaks it";
  return unit ? `(${unit})` : "";
}

const laneOf = (label) => /\/lane(\d)\//.exec(label)?.[1] ?? null;

export const isHard = (w, upper) => Number.isFinite(upper) && w >= upper * (1 - 1e-6);

// One weight as words: "hard", "not learned" or "2.3 s per second spent breaking it".
export function weightWords(w, info) {
  if (w === null || w === undefined) return info?.sign < 0 ? "the default bonus" : "not learned (hard)";
  if (info && info.sign > 0 && isHard(w, info.upper)) return "hard";
  if (info && info.sign < 0) return `a bonus of ${fmt(-w, 2)} s ${perUnit(info.unit)}`;
  return `${fmt(w, 2)} s ${info ? perUnit(info.unit) : ""}`.trim();
}

export function constraintWords(label, kind) {
  const lane = laneOf(label);
  return `${ACTION[kind] || kind}${lane ? ` (lane ${lane})` : ""}`;
}
