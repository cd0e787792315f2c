"""Execution of plans in MuJoCo: the executor loop, dispatch, traffic, replanning, the run
report and injected failures. See docs/execution.md."""
