"""The learning-session application: create, propose, answer, status, report, accept, replay.

Pure code behind small ports (:mod:`shared.sessions.ports`): an event log, a spec source, a
planner per spec version, a robot sink and a notifier. The learner service wires real
adapters to it; tests wire in-memory ones.
"""
