"""Policies: the planner as expert (``ExpertPolicy``) and expert rollouts (demonstrations).
See docs/environments.md."""
