"""Regenerate ``mavlink_dialect/trirotor.py`` from ``mavlink_dialect/trirotor.xml``.

Usage::

    python -m mavlink_dialect.generate              # rewrites mavlink_dialect/trirotor.py
    python -m mavlink_dialect.generate --output PATH

The dialect includes ``common.xml``; that file and everything it includes (``standard.xml``,
``minimal.xml``, found by following ``<include>`` tags rather than a hard-coded list) are copied
from the *installed* pymavlink package (``pymavlink/dialects/v20``) next to a copy of
``trirotor.xml`` in a temporary directory, and pymavlink's mavgen is run there (Python3, wire
protocol 2.0, XSD validation on). Using pymavlink's own copy of common.xml means the generated
module matches the pinned pymavlink version (see pyproject.toml) rather than whatever
mavlink/message_definitions checkout happens to be around.

The output is byte-reproducible (see ``_make_reproducible``); tests/test_dialect.py regenerates into a
temporary path and compares with the committed file byte for byte.

If ``mavlink_dialect/trirotor.py`` is missing or broken, ``python -m mavlink_dialect.generate`` cannot
run (``-m`` imports the package, whose ``__init__`` imports trirotor.py); run the file directly instead:
``python mavlink_dialect/generate.py`` (it imports nothing from the package).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
DIALECT_XML = PACKAGE_DIR / "trirotor.xml"
DEFAULT_OUTPUT = PACKAGE_DIR / "trirotor.py"
DIALECT_NAME = "trirotor"


class GenerationError(RuntimeError):
    """mavgen rejected the dialect (validation, duplicate ids/names, ...)."""


def pymavlink_v20_dir() -> Path:
    """The installed pymavlink's ``dialects/v20`` directory (holds common.xml & co.)."""
    import pymavlink

    return Path(pymavlink.__file__).resolve().parent / "dialects" / "v20"


def _includes(xml_path: Path) -> list[str]:
    root = ET.parse(xml_path).getroot()
    return [(inc.text or "").strip() for inc in root.findall("include")]


def collect_xml_files(dialect_xml: Path = DIALECT_XML, std_dir: Path | None = None) -> dict[str, Path]:
    """Map basename -> source path of the dialect XML and, transitively, everything it includes.

    The dialect itself comes from ``dialect_xml``; every included file comes from ``std_dir``
    (pymavlink's dialects/v20 by default). Order is deterministic (depth-first, dialect first).
    """
    std_dir = std_dir or pymavlink_v20_dir()
    files: dict[str, Path] = {dialect_xml.name: dialect_xml}
    todo = list(_includes(dialect_xml))
    while todo:
        name = todo.pop(0)
        if name in files:
            continue
        src = std_dir / name
        if not src.is_file():
            raise GenerationError(f"included file {name!r} not found in {std_dir}")
        files[name] = src
        todo.extend(_includes(src))
    return files


def _make_reproducible(text: str, tmpdir: str) -> str:
    """Guard the output against run-specific content.

    pymavlink 2.4.50's mavgen_python embeds no date, host or absolute path: the docstring's
    "Generated from:" line lists input basenames only, DIALECT comes from the output basename (always
    "trirotor.py" in the temp dir), and its output does not depend on set/dict hash order (checked by
    generating under different PYTHONHASHSEEDs). So nothing needs rewriting today. If a future mavgen
    starts embedding the temporary directory, fail loudly here rather than commit a module that
    differs on every run; then add the rewrite to this function.
    """
    for needle in {tmpdir, os.path.realpath(tmpdir), os.path.basename(tmpdir)}:
        if needle in text:
            raise GenerationError(
                f"generated module embeds the temporary path {needle!r}; fix _make_reproducible"
            )
    return text


def generate(
    output: Path | str = DEFAULT_OUTPUT, dialect_xml: Path | str = DIALECT_XML, verbose: bool = False
) -> Path:
    """Generate the dialect module at ``output``; returns the output path."""
    # lxml is a hard dependency of pymavlink, but mavgen silently skips validation when it is
    # missing; we want validation, so insist on it.
    try:
        import lxml.etree  # noqa: F401
    except ImportError as exc:  # pragma: no cover - lxml is a pymavlink dependency
        raise GenerationError("lxml is required for validated generation") from exc
    from pymavlink.generator import mavgen, mavparse

    output = Path(output).resolve()
    dialect_xml = Path(dialect_xml).resolve()
    files = collect_xml_files(dialect_xml)

    with tempfile.TemporaryDirectory(prefix="trirotor_mavgen_") as tmpdir:
        for name, src in files.items():
            shutil.copyfile(src, os.path.join(tmpdir, name))
        # The output basename fixes DIALECT = "trirotor" in the generated module, so always generate
        # into <tmp>/trirotor.py and copy afterwards, whatever --output is called.
        tmp_out = os.path.join(tmpdir, DIALECT_NAME + ".py")
        opts = mavgen.Opts(
            tmp_out,
            wire_protocol=mavparse.PROTOCOL_2_0,
            language="Python3",
            validate=True,
        )
        log = io.StringIO()
        try:
            with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
                ok = mavgen.mavgen(opts, [os.path.join(tmpdir, dialect_xml.name)])
        except SystemExit as exc:  # mavgen calls exit()/sys.exit() on some validation errors
            raise GenerationError(f"mavgen exited ({exc.code}):\n{log.getvalue()}") from exc
        if verbose:
            sys.stdout.write(log.getvalue())
        if not ok or not os.path.isfile(tmp_out):
            raise GenerationError(f"mavgen failed:\n{log.getvalue()}")
        if not opts.validate:  # mavgen turns this off if it could not load the XSD
            raise GenerationError(f"mavgen could not validate the XML:\n{log.getvalue()}")
        with open(tmp_out, encoding="utf-8") as f:
            text = f.read()
        text = _make_reproducible(text, tmpdir)

    output.parent.mkdir(parents=True, exist_ok=True)
    # newline="\n": identical bytes on every OS.
    with open(output, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
    return output


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--output", "-o", type=Path, default=DEFAULT_OUTPUT, help="output .py file (default: %(default)s)"
    )
    parser.add_argument("--verbose", "-v", action="store_true", help="show mavgen's own output")
    args = parser.parse_args(argv)
    try:
        out = generate(args.output, verbose=args.verbose)
    except GenerationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
