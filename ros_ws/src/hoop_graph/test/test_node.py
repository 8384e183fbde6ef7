"""Parameter specs and the start-up handshake's parsing."""

from __future__ import annotations

import pytest
from hoop_graph.params import (
    CONTROL_PERIOD_SPEC,
    MODE_SPEC,
    ParameterError,
    ParamSpec,
    check_config,
    parse_subscriber_counts,
)
from rclpy.parameter import Parameter


def test_spec_checks_type_range_and_choices_with_clear_errors():
    assert CONTROL_PERIOD_SPEC.check(0.005) == 0.005
    assert CONTROL_PERIOD_SPEC.check(1) == 1.0  # an integer is taken as a double
    with pytest.raises(ParameterError, match=r"parameter 'control_period' \(control period .*"
                       r"\[s\]\): -0.005 is out of range; allowed: \[0.0001, 1\] s"):
        CONTROL_PERIOD_SPEC.check(-0.005)
    with pytest.raises(ParameterError, match="expected a floating-point number"):
        CONTROL_PERIOD_SPEC.check("fast")
    with pytest.raises(ParameterError, match="allowed: one of lockstep, realtime"):
        MODE_SPEC.check("turbo")
    flag = ParamSpec("nullspace", Parameter.Type.BOOL, "flag")
    with pytest.raises(ParameterError, match="expected a boolean"):
        flag.check(1)
    with pytest.raises(ParameterError, match="not set"):
        check_config([flag], {})


def test_descriptors_carry_ranges_and_are_read_only():
    descriptor = CONTROL_PERIOD_SPEC.descriptor()
    assert descriptor.read_only and descriptor.description.endswith("[s]")
    assert descriptor.floating_point_range[0].from_value == 1e-4
    seed = ParamSpec("seed", Parameter.Type.INTEGER, "seed", "", 0, 10)
    assert seed.descriptor().integer_range[0].to_value == 10
    assert "one of" in MODE_SPEC.descriptor().additional_constraints


def test_subscriber_counts():
    assert parse_subscriber_counts("/a:1 /b/c:2,/d:0") == {"/a": 1, "/b/c": 2, "/d": 0}
    assert parse_subscriber_counts("") == {}
    with pytest.raises(ParameterError, match="expected 'topic:count'"):
        parse_subscriber_counts("/a")
