"""Learner service: hosts learning sessions over rule weights."""
