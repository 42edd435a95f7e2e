"""Every layer of a node's parameters validated the same way: each params file and ``-p``.

A node started with ``--params-file a.yaml --params-file b.yaml -p x:=1`` gets the layers merged
by rcl, later ones winning. rcl keeps the earlier value when a later layer gives the same
parameter another type (``spatial_lengthscale: "thirty"`` after the packaged ``30.0``), so the
mistake that gives exit 2 in a file alone was silently ignored once layered (issue 25). This
module checks every layer on its own, in order, against what the node declares (type and
range), so the outcome does not depend on the order: the first bad value names the parameter,
the layer (file path or ``-p``) and the reason.

The checks are plain Python (:func:`check_layers`); :func:`command_line_layers` reads the
layers that apply to one node from a command line (the params-file section names matched as rcl
matches them: ``/**`` any namespaces, ``*`` one name token).
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from stipp_contract.errors import ConfigError

__all__ = ["Declared", "check_layers", "command_line_layers", "declared_parameters",
           "section_matches", "type_name"]


@dataclass(frozen=True)
class Declared:
    """What a node declares for one parameter.

    Attributes:
        type: ``"bool" | "integer" | "double" | "string"`` or ``"<that> array"``.
        low: Smallest admissible number (None: no range).
        high: Largest admissible number (None: no range).
    """

    type: str
    low: float | None = None
    high: float | None = None


def type_name(value: Any) -> str | None:
    """The ROS parameter type a YAML value would become, or None if it is none of them."""
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "double"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list) and value:
        kinds = {type_name(v) for v in value}
        if len(kinds) == 1 and None not in kinds and not isinstance(value[0], list):
            return f"{kinds.pop()} array"
    return None


def check_layers(layers: Sequence[tuple[str, dict[str, Any]]],
                 declared: dict[str, Declared]) -> None:
    """Check each layer's values against the declared parameters, in order.

    Args:
        layers: ``(where, {name: value})`` per layer, e.g. ``("params file b.yaml", {...})``
            or ``("-p", {...})``.
        declared: Declared parameters by name; names not in it are left to the unknown-name
            check (:func:`stipp_contract.ros_io.unknown_parameter_overrides`).

    Raises:
        ConfigError: On the first value of the wrong type or out of range, naming the
            parameter, the layer and the reason.
    """
    for where, values in layers:
        for name, value in values.items():
            want = declared.get(name)
            if want is None:
                continue
            got = type_name(value)
            if value == [] and want.type.endswith(" array"):
                continue  # an empty YAML list fits every array type (rcl takes it as such)
            if got != want.type:
                raise ConfigError(
                    f"{where}: parameter {name!r} is {value!r} ({got or type(value).__name__}), "
                    f"the node declares a {want.type}"
                    + (" (write doubles with a decimal point, e.g. 30.0)"
                       if want.type == "double" and got == "integer" else ""))
            if want.low is None and want.high is None:
                continue
            numbers = value if isinstance(value, list) else [value]
            for v in numbers:
                low = -math.inf if want.low is None else want.low
                high = math.inf if want.high is None else want.high
                if isinstance(v, (int, float)) and not isinstance(v, bool) \
                        and not low <= v <= high:
                    raise ConfigError(f"{where}: parameter {name!r} is {v!r}, outside its range "
                                      f"[{want.low:g}, {want.high:g}]")


def section_matches(section: str, fqn: str) -> bool:
    """Whether a params-file section name applies to the node ``fqn`` (rcl's wildcards).

    Args:
        section: The section's name, namespaces joined by ``/`` (``/**/mapper``, ``robot1/*``).
        fqn: The node's fully qualified name (``/robot1/mapper``).
    """
    pattern = [t for t in section.split("/") if t]
    tokens = [t for t in fqn.split("/") if t]

    def match(p: int, t: int) -> bool:
        if p == len(pattern):
            return t == len(tokens)
        if pattern[p] == "**":
            return any(match(p + 1, u) for u in range(t, len(tokens) + 1))
        return t < len(tokens) and pattern[p] in ("*", tokens[t]) and match(p + 1, t + 1)

    return match(0, 0)


def _sections(doc: dict[Any, Any], prefix: str = "") -> list[tuple[str, dict[str, Any]]]:
    out = []
    for key, value in doc.items():
        if not isinstance(value, dict):
            continue
        where = f"{prefix}/{key}" if prefix else str(key)
        if isinstance(value.get("ros__parameters"), dict):
            out.append((where, value["ros__parameters"]))
        else:
            out += _sections(value, where)
    return out


def _flatten(values: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested parameter mappings (``a: {b: 1}``) as rcl names them (``a.b``)."""
    flat: dict[str, Any] = {}
    for key, value in values.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def command_line_layers(argv: Sequence[str], fqn: str) -> list[tuple[str, dict[str, Any]]]:
    """The parameter layers of a command line that apply to the node ``fqn``, in rcl's order.

    Params files in the order given, then the ``-p`` / ``--param`` overrides (which rcl
    applies after every file). Files are assumed readable and well formed (checked before,
    by :func:`stipp_contract.ros_io.check_params_files`).
    """
    import yaml

    files: list[tuple[str, dict[str, Any]]] = []
    overrides: dict[str, Any] = {}
    node = fqn.rstrip("/").rsplit("/", 1)[-1]
    in_ros = False
    for i, arg in enumerate(argv):
        arg = str(arg)
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--":
            in_ros = False
        elif in_ros and i + 1 < len(argv) and arg == "--params-file":
            path = str(argv[i + 1])
            doc = yaml.safe_load(pathlib.Path(path).read_text())
            values: dict[str, Any] = {}
            for section, params in _sections(doc if isinstance(doc, dict) else {}):
                name = section if section.startswith("/") else f"/{section}"
                if section_matches(name, fqn):
                    values.update(_flatten(params))
            files.append((f"params file {path}", values))
        elif in_ros and i + 1 < len(argv) and arg in ("-p", "--param") \
                and ":=" in str(argv[i + 1]):
            name, text = str(argv[i + 1]).split(":=", 1)
            if ":" in name:  # -p node:name:=value applies to that node only
                target, name = name.split(":", 1)
                if target != node:
                    continue
            try:
                overrides[name] = yaml.safe_load(text)
            except yaml.YAMLError:
                overrides[name] = text
    return files + ([("-p override", overrides)] if overrides else [])


def declared_parameters(node: Any) -> dict[str, Declared]:
    """What an rclpy node declares: each parameter's type and numeric range (node-side)."""
    names = {
        1: "bool", 2: "integer", 3: "double", 4: "string", 6: "bool array",
        7: "integer array", 8: "double array", 9: "string array",
    }
    out = {}
    for name, param in node.get_parameters_by_prefix("").items():
        kind = names.get(int(param.type_.value))
        if kind is None:
            continue
        desc = node.describe_parameter(name)
        ranges = list(desc.floating_point_range) or list(desc.integer_range)
        low = float(ranges[0].from_value) if ranges else None
        high = float(ranges[0].to_value) if ranges else None
        out[name] = Declared(kind, low, high)
    return out
