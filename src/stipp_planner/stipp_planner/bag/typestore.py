"""The message types a stipp bag holds: ROS 2 Jazzy's standard set plus ``stipp_msgs``.

ROS-free (no rclpy): bags are written, read and decoded with ``rosbags``' pure-Python CDR
codec, so the offline evaluator runs on any machine with numpy. The ``stipp_msgs`` definitions
come from the ``.msg`` files the interface package installs (``share/stipp_msgs/msg``, found
through ``AMENT_PREFIX_PATH``) or, in a source checkout, from ``src/stipp_msgs/msg``.

Reference: the recorded topics are those of the node graph (issue 7) for the survey of
Booth & Carpin, Section V (the final map is evaluated offline from the recording).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from stipp_planner.errors import DataError

#: The stipp_msgs message types, in dependency order (SampleArray embeds Sample).
STIPP_MESSAGES = (
    "Sample", "SampleArray", "FieldGrid", "GPHyperparameters", "PlannerStatus", "SurveyConfig",
)


def find_stipp_msg_dir() -> Path:
    """The directory holding ``stipp_msgs``' ``.msg`` files.

    Looks in ``<prefix>/share/stipp_msgs/msg`` for every prefix of ``AMENT_PREFIX_PATH``
    (an installed workspace or ``/opt/ros``), then walks up from this file for a colcon
    ``install/stipp_msgs`` or a source tree ``src/stipp_msgs``.

    Returns:
        The directory containing ``Sample.msg`` and the other definitions.

    Raises:
        DataError: No copy of the definitions was found.
    """
    candidates: list[Path] = []
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / "share" / "stipp_msgs" / "msg")
    for parent in Path(__file__).resolve().parents:
        candidates.append(parent / "install" / "stipp_msgs" / "share" / "stipp_msgs" / "msg")
        candidates.append(parent / "stipp_msgs" / "share" / "stipp_msgs" / "msg")
        candidates.append(parent / "src" / "stipp_msgs" / "msg")
    for directory in candidates:
        if (directory / "Sample.msg").is_file():
            return directory
    raise DataError(
        "cannot find the stipp_msgs message definitions (Sample.msg): expected them in "
        "<prefix>/share/stipp_msgs/msg for a prefix on AMENT_PREFIX_PATH, or in a source "
        "checkout's src/stipp_msgs/msg; source the workspace (install/setup.bash) first"
    )


def stipp_typestore(msg_dir: Path | None = None) -> Typestore:
    """A fresh ROS 2 Jazzy typestore with the ``stipp_msgs`` types registered.

    Args:
        msg_dir: Directory of the ``.msg`` files; found by :func:`find_stipp_msg_dir` if None.

    Returns:
        A typestore that serializes and deserializes every type a stipp bag records.

    Raises:
        DataError: The definitions are missing or do not parse.
    """
    msg_dir = find_stipp_msg_dir() if msg_dir is None else Path(msg_dir)
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for name in STIPP_MESSAGES:
        path = msg_dir / f"{name}.msg"
        try:
            types.update(get_types_from_msg(path.read_text(), f"stipp_msgs/msg/{name}"))
        except OSError as exc:
            raise DataError(f"cannot read the message definition {path}: {exc}") from exc
        except Exception as exc:  # rosbags raises its own parser errors
            raise DataError(f"the message definition {path} does not parse: {exc}") from exc
    store.register(types)
    return store


def register_embedded_schema(store: Typestore, msgtype: str, text: str, encoding: str) -> bool:
    """Register a type from the definition a bag embeds, if the store does not know it.

    Bags recorded by ``ros2 bag record`` on a robot embed every type's full definition
    (``ros2msg`` text with its dependencies), so foreign types decode without their packages.

    Args:
        store: The typestore to extend.
        msgtype: Type name, e.g. ``"sensor_msgs/msg/Temperature"``.
        text: The embedded definition.
        encoding: ``"ros2msg"`` (supported) or ``"ros2idl"``.

    Returns:
        True if the type is (now) known to the store, False if the definition was unusable.
    """
    if msgtype in store.fielddefs:
        return True
    if encoding != "ros2msg" or not text:
        return False
    try:
        store.register(get_types_from_msg(text, msgtype))
    except Exception:  # an unusable foreign definition only makes that topic undecodable
        return False
    return msgtype in store.fielddefs


def schema_difference(store: Typestore, msgtype: str, text: str, encoding: str) -> str | None:
    """How a bag's embedded definition of a type the store knows differs from the store's.

    A bag recorded with another version of ``stipp_msgs`` (a field added, renamed or retyped)
    holds CDR bytes that the installed definition decodes into garbage or not at all; that is
    a schema mismatch, not a corrupted file.

    Args:
        store: The typestore (the installed definitions).
        msgtype: Type name, e.g. ``"stipp_msgs/msg/Sample"``.
        text: The bag's embedded definition.
        encoding: Its encoding; only ``"ros2msg"`` is compared.

    Returns:
        ``None`` if the definitions agree (or cannot be compared), else a one-line description
        of the first difference, naming both field lists.
    """
    if msgtype not in store.fielddefs or encoding != "ros2msg" or not text:
        return None
    try:
        theirs = get_types_from_msg(text, msgtype).get(msgtype)
    except Exception:  # noqa: BLE001 - an unparsable definition is compared as unknown
        return None
    if theirs is None:
        return None
    ours = store.fielddefs[msgtype]

    def fields(defn: Any) -> list[str]:
        return [f"{name}: {_type_text(desc)}" for name, desc in defn[1]]

    if fields(theirs) == fields(ours):
        return None
    return (f"the bag's {msgtype} has fields [{', '.join(fields(theirs))}], the installed "
            f"definition [{', '.join(fields(ours))}]")


def _type_text(desc: Any) -> str:
    """A rosbags field description as short text (``float64``, ``std_msgs/msg/Header``)."""
    kind, detail = desc
    if isinstance(detail, tuple) and len(detail) == 2 and isinstance(detail[0], str):
        return detail[0]
    if isinstance(detail, tuple) and len(detail) == 2:  # arrays / sequences: (inner, size)
        return f"{_type_text(detail[0])}[{detail[1] or ''}]"
    return str(detail)
