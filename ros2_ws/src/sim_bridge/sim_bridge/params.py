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


def spin_node(node_factory, name: str, args=None, startup_errors=(ValueError, KeyError, OSError, RuntimeError)) -> int:
    """The `main()` of a node (ROS 2 demos' pattern): rclpy.init, build the node, spin until
    Ctrl-C or an external shutdown, destroy it, shut down. A construction error of the kinds in
    `startup_errors` (bad parameters, a bad suite or policy file) is one FATAL line naming the node
    and exit code 1, not a traceback."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=args)
    node = None
    try:
        try:
            node = node_factory()
        except startup_errors as exc:
            rclpy.logging.get_logger(name).fatal(f"cannot start: {exc}")
            return 1
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
