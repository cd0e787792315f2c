"""The expert's makespan in kinematic mode against abstract mode (issue 15 point 6)."""

from __future__ import annotations

import pytest

from mhandling.bench.agreement import AGREEMENT_TARGET, agreement_one, agreement_table


@pytest.mark.parametrize("env", ["TwoArmsOneMobile", "SimpleFactory"])
def test_the_kinematic_expert_takes_what_the_abstract_one_does(env: str) -> None:
    # measured 1.03 and 1.02 on seed 0; before the taker's travel ran inside the arc, the
    # mobile robots moved in early and the expert followed the timeline: 1.42 and 1.41
    row = agreement_one(env, 0)
    assert row.end == "delivered"
    assert row.ratio is not None and row.ratio <= AGREEMENT_TARGET
    assert agreement_table([row]).row_count == 1
