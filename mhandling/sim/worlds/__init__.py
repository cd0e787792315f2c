"""Worlds that apply the executor's control steps: the ``World`` protocol, the kinematic world
and the physics world. See docs/execution.md."""
