"""ROS parameters <-> config dataclasses (adapter side): one parameter per field, same name and
default. Any node of the workspace can use it: `config = declare_config(self, MyConfig)`."""

from __future__ import annotations

from dataclasses import fields

from rcl_interfaces.msg import ParameterDescriptor


def declare_values(node, config_cls) -> dict:
    """Declare one parameter per field of `config_cls` (default = the field's default) and return
    the values, coerced to each default's type (so `-p rate:=40` fills a float field).

    Raises ValueError naming the parameter when a value cannot be coerced.
    """
    values = {}
    for f in fields(config_cls):
        node.declare_parameter(f.name, f.default, ParameterDescriptor(dynamic_typing=True))
        value, kind = node.get_parameter(f.name).value, type(f.default)
        if kind is bool and not isinstance(value, bool):
            raise ValueError(f"parameter {f.name}: expected true/false, got {value!r}")
        try:
            values[f.name] = kind(value)
        except (TypeError, ValueError):
            raise ValueError(f"parameter {f.name}: expected {kind.__name__}, got {value!r}") from None
    return values


def declare_config(node, config_cls):
    """`config_cls(**declare_values(node, config_cls))`: its __post_init__ validates the values."""
    return config_cls(**declare_values(node, config_cls))
