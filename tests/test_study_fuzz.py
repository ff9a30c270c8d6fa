"""Random edits of a valid study file: the command line either refuses it with one message that
names the file or key (exit 2), runs it to the end (0) or reports a run that failed (1); never a
traceback.

Cheap by design: the base study is two steps on the coarsest bead without pictures or VTX
(about a second); an edited study that would cost more (a finer mesh, a longer time, pictures,
cracks, other element degrees) is only loaded. More examples, e.g. before a release:
``DOLFINX_XFEM_FUZZ_EXAMPLES=500`` (random, not derandomized).
"""

from dolfinx_xfem import bead
from dolfinx_xfem.cli import main

import contextlib
import io
import logging
import os
import pathlib
import re
import tempfile

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from test_cli import small_study

FUZZ_EXAMPLES = int(os.environ.get("DOLFINX_XFEM_FUZZ_EXAMPLES", "0"))
SETTINGS = settings(max_examples=FUZZ_EXAMPLES or 30, deadline=None,
                    derandomize=not FUZZ_EXAMPLES, database=None,
                    suppress_health_check=[HealthCheck.too_slow])
BASE = small_study()
TEXT = bead.bead_study_to_toml(BASE)
LINES = TEXT.splitlines()
KEY_LINES = [i for i, line in enumerate(LINES) if re.match(r"^\w+ = ", line)]

NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(
    lambda x: {"nan": "nan", "inf": "inf", "-inf": "-inf"}.get(repr(x), repr(x))),
    st.integers(-10**6, 10**6).map(str),
    st.sampled_from(["0", "-1", "1e300", "-0.0", "1e-300", "0x10", "1_000"]))
VALUES = st.one_of(
    NUMBERS, st.sampled_from(["true", "false", '""', '"faces"', '"x"', "[]", "[1.0, nan]",
                              "[-1]", '["shell"]', '["core", "nowhere"]', "{}", "{a = 1}",
                              "[[1]]", "1979-05-27", '"\\u00e9"']),
    st.text(max_size=8))  # mostly not TOML at all


def replace_value(lines, index, value):
    key = lines[index].split(" = ", 1)[0]
    lines[index] = f"{key} = {value}"


SCALE = st.tuples(st.just("scale"), st.sampled_from(KEY_LINES), st.one_of(
    st.sampled_from([0.5, 0.9, 1.1, 2.0]), st.sampled_from([0.0, -1.0, 10.0, 1e-3, 1e3])))
EDITS = st.one_of(
    SCALE,
    st.tuples(st.just("value"), st.sampled_from(KEY_LINES), VALUES),
    st.tuples(st.just("delete"), st.integers(0, len(LINES) - 1), st.none()),
    st.tuples(st.just("duplicate"), st.integers(0, len(LINES) - 1), st.none()),
    st.tuples(st.just("rename"), st.sampled_from(KEY_LINES), st.sampled_from(["x", "_", "S"])),
    st.tuples(st.just("insert"), st.integers(0, len(LINES)),
              st.sampled_from(["extra = 1", "[extra]", "[materials.extra]", "[[cracks.initial]]",
                               "[[cracks.initial]]\nangle_degrees = 10.0\nlength = 0.05", "=",
                               "[output]"])),
)


def apply(edits, truncate, raw_byte) -> bytes:
    lines = list(LINES)
    for kind, index, argument in edits:
        if kind in ("value", "scale", "rename") and not re.match(r"^\w+ = ", lines[index]):
            continue  # the line was edited away
        if kind == "value":
            replace_value(lines, index, argument)
        elif kind == "scale":
            value = lines[index].split(" = ", 1)[1].split("  #")[0]
            replace_value(lines, index, _scaled(value, argument))
        elif kind == "delete":
            lines[index] = ""
        elif kind == "duplicate":
            lines.insert(index, lines[index])
        elif kind == "rename":
            lines[index] = lines[index].replace(" = ", f"{argument} = ", 1)
        else:
            lines.insert(index, argument)
    data = "\n".join(lines).encode()
    if truncate is not None:
        data = data[: int(truncate * len(data))]
    if raw_byte is not None:
        position, byte = raw_byte
        position = int(position * len(data))
        data = data[:position] + bytes([byte]) + data[position:]
    return data


def _scaled(value: str, factor: float) -> str:
    """A number times ``factor`` (an integer stays one); anything else as it is."""
    try:
        return str(round(int(value) * factor)) if value.lstrip("-").isdigit() else repr(
            float(value) * factor)
    except ValueError:
        return value


def cheap(study) -> bool:
    """A run of the study costs about what the base study costs."""
    t, b = study.time, BASE.time
    return (study.geometry == BASE.geometry and study.discretisation == BASE.discretisation
            and not study.output.pictures and not study.cracks.initial
            and not study.growth.enabled and t.end_time <= 2 * b.end_time
            and t.initial_step >= 1e-3 * b.initial_step and t.max_step >= 0.1 * b.max_step)


@SETTINGS
@given(edits=st.one_of(st.lists(SCALE, min_size=1, max_size=2),  # mostly valid: these are run
                       st.lists(EDITS, min_size=1, max_size=2)),
       truncate=st.one_of(st.none(), st.none(), st.none(), st.floats(0.0, 1.0)),
       raw_byte=st.one_of(st.none(), st.none(), st.none(),
                          st.tuples(st.floats(0.0, 1.0), st.integers(0, 255))))
def test_an_edited_study_is_refused_with_a_message_or_runs(edits, truncate, raw_byte):
    with tempfile.TemporaryDirectory() as root:
        path = pathlib.Path(root) / "study.toml"
        path.write_bytes(apply(edits, truncate, raw_byte))
        out = pathlib.Path(root) / "out"
        try:
            study = bead.load_bead_study(path)
        except ValueError:
            study = None  # main() must say why, below
        if study is not None and not cheap(study):
            event("valid, not run")
            return
        event("refused" if study is None else "run")
        err, stdout = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(stdout):
            code = main(["run", str(path), "--output", str(out), "--no-progress", "--quiet"])
        _forget_log_handler()
        text = err.getvalue()
        event(f"exit {code}")
        assert "Traceback" not in text and "internal error" not in text, text
        messages = [line for line in text.splitlines() if line.startswith("dolfinx-xfem: ")]
        if code == 0:
            assert study is not None and "wrote:" in stdout.getvalue() and not messages
            return
        assert len(messages) == 1, text
        if code == 2:
            assert study is None, text  # only the study file can be wrong here
            assert messages[0].startswith("dolfinx-xfem: error: ") and str(path) in messages[0]
        else:
            assert code == 1 and messages[0].startswith("dolfinx-xfem: run failed: "), text


def _forget_log_handler() -> None:
    """main() makes its log handler on the stream of the moment; the next example's differs."""
    logger = logging.getLogger("dolfinx_xfem")
    for handler in [h for h in logger.handlers if getattr(h, "_dolfinx_xfem", False)]:
        logger.removeHandler(handler)
