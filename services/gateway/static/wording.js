// Learned weights in words a fleet manager can act on, per rule, in physical units.
//
// A weight is seconds of travel per unit of the constraint's feature (ConstraintInfo.unit:
// "s per s of violation", "s per m of violation" or "s per violating edge"): a robot breaks
// the rule only when that saves more time than the weight times the violation. A penalty at its
// upper bound is "hard" (the number is a bound, never shown). Provisional: the page words the
// result itself from GET /sessions/{id}/revised-spec (rules[].constraint, rule_id, rule_name,
// sign, unit, weight, interval, soft) and the constraints' bounds (lower, upper); a server-side
// wording replaces ruleSummaries() when it exists.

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

// Per rule: {rule_id, rule_name, status: "made soft" | "learned" | "kept hard", sentence, details[]}.
// made soft: the learned paths now break it; learned: answers narrowed its weight but the
// paths still obey it; kept hard: no answer was about it (its weight is still its bound).
export function ruleSummaries(rules, constraints) {
  const info = new Map(constraints.map((c) => [c.label, c]));
  const byRule = new Map();
  for (const r of rules) {
    if (!byRule.has(r.rule_id)) byRule.set(r.rule_id, { rule_id: r.rule_id, rule_name: r.rule_name || r.rule_id, items: [] });
    byRule.get(r.rule_id).items.push({ r, c: info.get(r.constraint) });
  }
  return [...byRule.values()].map(({ rule_id, rule_name, items }) => {
    const penalties = items.filter(({ r }) => r.sign === "penalty");
    const asked = ({ r, c }) => {
      if (!c) return false;
      if (r.interval) return r.interval[0] > c.lower + 1e-6 * Math.max(1, Math.abs(c.upper)) || r.interval[1] < c.upper * (1 - 1e-6);
      return !isHard(r.weight, c.upper);
    };
    const soft = penalties.filter(({ r }) => r.soft);
    const learned = penalties.filter(asked);
    const details = items.map(({ r, c }) => {
      const range =
        r.interval && c && !(isHard(r.interval[1], c.upper) && r.sign === "penalty")
          ? ` (between ${fmt(Math.abs(r.interval[r.sign === "penalty" ? 0 : 1]), 2)} and ${fmt(Math.abs(r.interval[r.sign === "penalty" ? 1 : 0]), 2)} s)`
          : "";
      return `${constraintWords(r.constraint, c?.kind || r.constraint.split("/").at(-1))}: ${weightWords(r.weight, c)}${range}`;
    });
    const lowest = (xs) => xs.reduce((a, b) => (a.r.weight <= b.r.weight ? a : b));
    if (soft.length) {
      const { r, c } = lowest(soft);
      return {
        rule_id,
        rule_name,
        status: "made soft",
        sentence:
          r.weight < 0.05
            ? `robots now break it (${constraintWords(r.constraint, c?.kind)}) whenever that saves time.`
            : `robots now break it (${constraintWords(r.constraint, c?.kind)}) when that saves more than ${fmt(r.weight, 1)} s ${perUnit(r.unit)}.`,
        details,
      };
    }
    if (learned.length) {
      const { r, c } = lowest(learned);
      const lo = r.interval ? r.interval[0] : r.weight;
      const finite = !isHard(r.weight, c?.upper);
      return {
        rule_id,
        rule_name,
        status: "learned",
        sentence: finite
          ? `the site accepts up to ${fmt(r.weight, 1)} s of detour ${perUnit(r.unit)} to avoid ${constraintWords(r.constraint, c?.kind)}.`
          : `the site accepts at least ${fmt(lo, 1)} s of detour ${perUnit(r.unit)} to avoid ${constraintWords(r.constraint, c?.kind)}; still hard.`,
        details,
      };
    }
    return { rule_id, rule_name, status: "kept hard", sentence: penalties.length ? "never asked: no answer was about this rule, so robots still never break it." : "unchanged.", details };
  });
}
