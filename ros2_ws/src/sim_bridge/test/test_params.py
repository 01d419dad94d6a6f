"""sim_bridge.params: one ROS parameter per config field, nested configs as `<field>.<name>`."""

from dataclasses import dataclass, field

import pytest

from sim_bridge.params import declare_config, parameter_fields


@dataclass(frozen=True)
class _Inner:
    calls: int = 3
    margin_m: float = 0.005

    def __post_init__(self) -> None:
        if self.calls < 0:
            raise ValueError(f"inner.calls: must be >= 0, got {self.calls}")


@dataclass(frozen=True)
class _Outer:
    rate_hz: float = 40.0
    enabled: bool = True
    inner: _Inner = field(default_factory=_Inner)


class _FakeNode:
    """declare_parameter / get_parameter as rclpy's Node has them, over a dict of overrides
    (what `--ros-args -p name:=value` gives)."""

    def __init__(self, overrides: dict):
        self.overrides, self.declared = dict(overrides), []

    def declare_parameter(self, name, default, descriptor=None):
        self.declared.append((name, default))

    def get_parameter(self, name):
        value = self.overrides.get(name, dict(self.declared)[name])
        return type("P", (), {"value": value})()


def test_nested_fields_are_dotted_parameters_in_order():
    assert [(n, d) for n, d, _, _ in parameter_fields(_Outer)] == [
        ("rate_hz", 40.0),
        ("enabled", True),
        ("inner.calls", 3),
        ("inner.margin_m", 0.005),
    ]
    assert [(owner, name) for _, _, owner, name in parameter_fields(_Outer)][2:] == [
        (_Inner, "calls"),
        (_Inner, "margin_m"),
    ]


def test_declare_config_builds_the_nested_config_from_its_parameters():
    node = _FakeNode({"inner.calls": 0, "rate_hz": 10})  # an int for a float field is coerced
    cfg = declare_config(node, _Outer)
    assert cfg == _Outer(rate_hz=10.0, enabled=True, inner=_Inner(calls=0, margin_m=0.005))
    assert isinstance(cfg.rate_hz, float)
    assert [n for n, _ in node.declared] == ["rate_hz", "enabled", "inner.calls", "inner.margin_m"]


def test_a_bad_nested_value_names_the_dotted_parameter():
    with pytest.raises(ValueError, match="parameter inner.margin_m: expected float"):
        declare_config(_FakeNode({"inner.margin_m": "wide"}), _Outer)
    with pytest.raises(ValueError, match="inner.calls: must be >= 0"):
        declare_config(_FakeNode({"inner.calls": -1}), _Outer)


SPIN_SCRIPT = """
import sys, rclpy
from sim_bridge.params import spin_node

def factory():
    node = rclpy.create_node("spin_node_probe")
    def fail():
        if sys.argv[1] == "after_shutdown":
            rclpy.shutdown()  # what rclpy's SIGINT handler does before the interrupted take raises
        raise RuntimeError("Unable to convert call argument '0' to Python object")
    node.create_timer(0.01, fail)
    return node

sys.exit(spin_node(factory, "spin_node_probe", []))
"""


@pytest.mark.parametrize("case, code", [("after_shutdown", 0), ("while_running", 1)])
def test_spin_node_takes_a_runtime_error_after_shutdown_as_the_shutdown_and_any_other_as_a_crash(case, code):
    import subprocess
    import sys
    done = subprocess.run([sys.executable, "-c", SPIN_SCRIPT, case], capture_output=True, text=True, timeout=60)
    assert done.returncode == code, done.stderr
    assert ("Traceback" in done.stderr) == (code != 0), done.stderr
