"""trirotor-sil MAVLink dialect (``trirotor.xml`` = common.xml + TRI_* messages, wire protocol 2.0).

Exports
-------
``mavlink``
    The generated dialect module (``mavlink_dialect/trirotor.py``): message classes, enums and the
    ``MAVLink`` pack/parse class, common.xml messages included.
``new_mav(src_system, src_component)``
    A ``mavlink.MAVLink`` with no file attached, for ``msg.pack(mav)`` / ``mav.parse_buffer(...)``.
``mavutil_connection(device, source_system, source_component, **kw)``
    A ``pymavlink.mavutil.mavlink_connection`` that speaks this dialect.
``DIALECT_MESSAGE_IDS``
    ``{name: id}`` of the messages defined by trirotor.xml itself (not its includes).

Regenerate ``trirotor.py`` after editing the XML with ``python -m mavlink_dialect.generate``.
"""

from __future__ import annotations

import os

# MAVLINK20 must be in the environment before pymavlink.mavutil is first imported: at import time
# mavutil calls set_dialect(os.environ["MAVLINK_DIALECT"]) and picks pymavlink.dialects.v10.* (MAVLink 1
# framing) unless MAVLINK20 is set; mavutil.mavlink20() also reads it on every call. The generated
# module itself is 2.0-only, but set it here, before any pymavlink import in this package, so that
# whoever imports us before mavutil gets a consistent 2.0 mavutil.
os.environ["MAVLINK20"] = "1"

import sys  # noqa: E402
import xml.etree.ElementTree as _ET  # noqa: E402
from pathlib import Path as _Path  # noqa: E402
from types import ModuleType  # noqa: E402
from typing import Any  # noqa: E402

from . import trirotor as mavlink  # noqa: E402

__all__ = ["DIALECT", "DIALECT_MESSAGE_IDS", "mavlink", "mavutil_connection", "new_mav"]

DIALECT = "trirotor"
_DIALECT_XML = _Path(__file__).resolve().parent / "trirotor.xml"


def _load_dialect_message_ids() -> dict[str, int]:
    # Read from the XML (the source of truth for "our own" messages; the generated module flattens in
    # every common.xml message too). tests/test_dialect.py checks these agree with the generated module.
    root = _ET.parse(_DIALECT_XML).getroot()
    msgs = [(m.get("name", ""), int(m.get("id", "-1"))) for m in root.iter("message")]
    return dict(sorted(msgs, key=lambda item: item[1]))


DIALECT_MESSAGE_IDS: dict[str, int] = _load_dialect_message_ids()


def _register_with_pymavlink() -> None:
    """Make ``pymavlink.dialects.v20.trirotor`` resolve to our generated module (in-process only).

    mavutil.set_dialect(name) can only find dialects inside pymavlink's own package: it does
    ``__import__("pymavlink.dialects.v20." + name)`` and, if that fails, tries to *generate* the module
    into site-packages from an XML it won't find. mavutil calls set_dialect(current_dialect) by itself
    (mavfile.auto_mavlink_version, on the first MAVLink 2 byte read by a link whose dialect module is
    1.0), and callers may pass ``dialect="trirotor"`` or set MAVLINK_DIALECT=trirotor. Aliasing the
    module in sys.modules and as an attribute of the v20 package makes all of those resolve to this very
    module object instead of failing. No file is written into pymavlink.
    """
    import pymavlink.dialects.v20 as v20  # after MAVLINK20 is set

    name = f"{v20.__name__}.{DIALECT}"
    existing = sys.modules.get(name)
    if existing is not None and existing is not mavlink:
        raise ImportError(f"{name} already refers to a different module ({existing!r})")
    sys.modules[name] = mavlink
    setattr(v20, DIALECT, mavlink)


_register_with_pymavlink()


def new_mav(src_system: int, src_component: int) -> mavlink.MAVLink:
    """A MAVLink 2 protocol object with no file, for packing (``msg.pack(mav)``) and parsing
    (``mav.parse_buffer(data)`` / ``mav.parse_char``). ``mav.send`` needs a file, so don't call it."""
    mav = mavlink.MAVLink(None, srcSystem=src_system, srcComponent=src_component)
    mav.robust_parsing = True
    return mav


def _use_dialect() -> ModuleType:
    """Point pymavlink.mavutil's process-global dialect at our module; returns mavutil.

    Pitfall: mavutil has no per-connection dialect. ``mavfile.__init__`` builds ``self.mav`` from the
    module-global ``mavutil.mavlink`` and its methods read constants from that global at call time.
    ``mavutil.set_dialect()`` is the official way to change it, but it only looks in
    ``pymavlink.dialects.v{10,20}`` and chooses between them from the MAVLINK20 environment variable at
    call time. So we (1) re-assert MAVLINK20 (someone may have popped it), (2) assign the global (and
    ``current_dialect``, which _register_with_pymavlink() made resolvable) directly, every time a
    connection is made, because any other code in the process calling ``mavutil.set_dialect(...)``
    switches the global for all *later* connections (already-open ones keep their parser).
    Side effect, by design: the whole process now speaks trirotor through mavutil. A MAVLink 1 link
    someone opened earlier with a pymavlink dialect switches to this module (a common.xml superset) on
    its first MAVLink 2 frame, since auto_mavlink_version() re-runs set_dialect(current_dialect).
    """
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil  # import after MAVLINK20 is set

    mavutil.mavlink = mavlink
    mavutil.current_dialect = DIALECT
    return mavutil


def mavutil_connection(device: str, source_system: int, source_component: int, **kw: Any) -> Any:
    """``pymavlink.mavutil.mavlink_connection(device, ...)`` speaking the trirotor dialect.

    ``kw`` is passed through (e.g. ``udp_timeout``, ``autoreconnect``, ``baud``). ``dialect`` is
    accepted only as ``"trirotor"``: any other value would swap mavutil's global dialect to one that
    cannot decode TRI_* messages. Both TRI_* and common.xml messages are decoded, e.g.
    ``conn.recv_match(type="TRI_LOCAL_TRUTH", blocking=True, timeout=1)``.
    """
    dialect = kw.pop("dialect", DIALECT)
    if dialect != DIALECT:
        raise ValueError(f"mavutil_connection speaks only the {DIALECT!r} dialect, not {dialect!r}")
    mavutil = _use_dialect()
    conn = mavutil.mavlink_connection(
        device, source_system=source_system, source_component=source_component, **kw
    )
    if not isinstance(conn.mav, mavlink.MAVLink):  # defensive: would mean mavutil changed how it picks
        conn.close()
        raise RuntimeError(f"mavutil created a {type(conn.mav).__module__} parser, not {mavlink.__name__}")
    return conn
