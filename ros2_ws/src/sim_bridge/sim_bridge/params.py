"""ROS parameters <-> config dataclasses (adapter side): one parameter per field, same name and
default. Any node of the workspace can use it: `config = declare_config(self, MyConfig)`.

rcl_interfaces is imported only where a parameter is declared, so the field helpers
(`parameter_fields`, used by `gail-footstep params`) load no ROS message types.

A field whose default is itself a config dataclass (`field(default_factory=Nested)`) is one
parameter per nested field, named `<field>.<nested field>` (ROS 2's dotted parameter names)."""

from __future__ import annotations

import dataclasses
from dataclasses import fields


def nested_config(f: dataclasses.Field) -> type | None:
    """The config dataclass a field nests (its default_factory), or None for a plain field."""
    factory = f.default_factory
    return factory if factory is not dataclasses.MISSING and dataclasses.is_dataclass(factory) else None


def parameter_fields(config_cls, prefix: str = "") -> list[tuple[str, object, type, str]]:
    """(parameter name, default, owning dataclass, field name) of every leaf field, nested ones
    as `<field>.<nested field>`, in declaration order."""
    out = []
    for f in fields(config_cls):
        nested = nested_config(f)
        if nested is not None:
            out += parameter_fields(nested, f"{prefix}{f.name}.")
        else:
            out.append((prefix + f.name, f.default, config_cls, f.name))
    return out


def declare_values(node, config_cls, prefix: str = "") -> dict:
    """Declare one parameter per field of `config_cls` (default = the field's default) and return
    the values, coerced to each default's type (so `-p rate:=40` fills a float field); a nested
    config's value is that dataclass, built from its own `<field>.<name>` parameters.

    Raises ValueError naming the parameter when a value cannot be coerced.
    """
    from rcl_interfaces.msg import ParameterDescriptor

    values = {}
    for f in fields(config_cls):
        name = prefix + f.name
        nested = nested_config(f)
        if nested is not None:
            values[f.name] = nested(**declare_values(node, nested, name + "."))
            continue
        node.declare_parameter(name, f.default, ParameterDescriptor(dynamic_typing=True))
        value, kind = node.get_parameter(name).value, type(f.default)
        if kind is bool and not isinstance(value, bool):
            raise ValueError(f"parameter {name}: expected true/false, got {value!r}")
        try:
            values[f.name] = kind(value)
        except (TypeError, ValueError):
            raise ValueError(f"parameter {name}: expected {kind.__name__}, got {value!r}") from None
    return values


def declare_config(node, config_cls):
    """`config_cls(**declare_values(node, config_cls))`: its __post_init__ validates the values."""
    return config_cls(**declare_values(node, config_cls))


def spin_until_shutdown(spin) -> None:
    """Run `spin()` (an executor's or rclpy's spin) until the context shuts down. A signal can shut
    it down while rclpy converts a message or builds a wait set, which surfaces as a RuntimeError
    (rclpy's RCLError is one): with the context down that is the shutdown, anything else
    propagates."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    try:
        spin()
    except ExternalShutdownException:
        pass
    except RuntimeError:
        if rclpy.ok():
            raise


def spin_node(node_factory, name: str, args=None, startup_errors=(ValueError, KeyError, OSError, RuntimeError)) -> int:
    """The `main()` of a node (ROS 2 demos' pattern): rclpy.init, build the node, spin until
    Ctrl-C or an external shutdown, destroy it, shut down. A construction error of the kinds in
    `startup_errors` (bad parameters, a bad suite or policy file) is one FATAL line naming the node
    and exit code 1, not a traceback.

    A SIGINT that lands while rclpy converts a taken message to Python surfaces as rclpy's
    RuntimeError ("Unable to convert call argument '0'"), not as KeyboardInterrupt: rclpy's signal
    handler has shut the context down by then, so a RuntimeError with the context down is that
    shutdown, and any other RuntimeError propagates."""
    import rclpy

    rclpy.init(args=args)
    node = None
    try:
        try:
            node = node_factory()
        except startup_errors as exc:
            rclpy.logging.get_logger(name).fatal(f"cannot start: {exc}")
            return 1
        spin_until_shutdown(lambda: rclpy.spin(node))
    except KeyboardInterrupt:
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
