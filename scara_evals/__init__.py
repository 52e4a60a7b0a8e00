"""Evaluation: one rollout function, one metrics function, scenarios, reports and plots (``scara-eval``)."""
