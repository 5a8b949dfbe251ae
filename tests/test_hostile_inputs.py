"""Hostile inputs (issue 9) for robot loading, input/output files, numbers and the launcher.

Every case states what must happen: a :class:`~robocal.errors.RobocalError` naming the problem (no
other exception type), and for the command line an exit status of 0, 1, 2 or 130, no traceback on
stderr, and input files left byte for byte as they were.
"""

from __future__ import annotations

import codecs
import json
import math
import os
import re
import signal
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import digest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from problems import launcher_restored

import robocal
from robocal import _launch
from robocal.checks import check_count, check_finite_number, check_positive, check_vector
from robocal.errors import InputFileNotFound, InvalidInput, RobocalError
from robocal.files import (
    check_output,
    decode_text,
    plot_format,
    read_text_file,
    sibling_path,
    write_atomic,
)

ROOT = Path(__file__).resolve().parents[1]
FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

URDF = """<robot name="two">
  <link name="base"/><link name="l1"/><link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="{axis}"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="tool"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/>{mimic}
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""
GOOD = URDF.format(axis="0 0 1", mimic="")


def run_cli(cli, *calls):
    """Run ``robocal ARGS`` in-process (the ``cli`` fixture) for each ``(args, inputs)`` call;
    returns one (status, stdout, stderr) per call. ``cli`` asserts the issue-9 invariants on each:
    an exit status of 0, 1, 2 or 130, no traceback on stderr, every input file unchanged."""
    return [cli(args, inputs) for args, inputs in calls]


@pytest.fixture(autouse=True)
def _restore_signal_handlers():
    """In-process calls of the launcher install its handlers: give pytest its own back."""
    with launcher_restored():
        yield


# -- robots and URDFs ---------------------------------------------------------------------------
@pytest.mark.parametrize("text, match", [
    (URDF.format(axis="0 0 0", mimic=""), r"joint 'j1' has an axis of zero length"),
    (URDF.format(axis="0 0 1e-30", mimic=""), r"axis of zero length"),
    (URDF.format(axis="0 0 nan", mimic=""), r"'j1' <axis xyz> = '0 0 nan' must be 3 finite"),
    (URDF.format(axis="0 1", mimic=""), r"must be 3 finite numbers"),
    (URDF.format(axis="0 0 1", mimic='<mimic joint="j1" multiplier="2"/>'),
     r"joint 'j2' of the URDF string mimics joint 'j1'"),
    (GOOD.replace('<parent link="l1"/>', '<parent link="lx"/>'), r"parent link \[lx\] of joint \[j2\]"),
    (GOOD.replace('<limit lower="-1" upper="1" effort="1" velocity="1"/>', "", 1),
     r"not a valid URDF string: Joint \[j1\] is of type REVOLUTE but it does not specify limits"),
    (GOOD.replace('effort="1" ', "", 1), r"joint \[j1\]: limit has no effort"),
    (GOOD.replace('type="revolute"', 'type="hinge"', 1), r"type 'hinge'; valid types"),
    (GOOD.replace("<robot", "<robt").replace("</robot>", "</robt>"), r"root element is <robt>"),
    (GOOD[:-20], r"cannot parse URDF string: .*line"),
    ("", r"cannot parse"),
    ("<robot name='x'/>", r"defines no links"),
    ("<robot name='x'><link name='a'/></robot>", r"no moving joint"),
    (GOOD.replace('<origin xyz="1 0 0"/>', '<origin xyz="1 0 inf"/>'), r"<origin xyz>"),
    (GOOD.replace('lower="-1"', 'lower="abc"', 1), r"<limit lower>"),
    (GOOD.replace('<parent link="base"/>', '<parent link="tool"/>'), r"loop through the links"),
    (GOOD.replace('<link name="l1"/>', '<link name="l1"/><link name="l1"/>'), r"'l1' is not unique"),
    (GOOD.replace('<link name="base"/>', '<link name="base"/><link name="x"/>'), r"Two root links"),
    (GOOD.replace('<robot name="two">', "<robot>"), r"No name given for the robot"),
    (GOOD.replace('lower="-1" upper="1"', 'lower="1" upper="-1"', 1), r"\[1, -1\] have lower >= upper"),
    (GOOD.replace('upper="1"', 'upper="1e300"', 1), r"exceed 1e6 rad or m"),
    (GOOD.replace('<origin xyz="1 0 0"/>', '<origin xyz="1e300 0 0"/>'), r"more than 10000 m away"),
    (GOOD.replace('type="revolute"', 'type="floating"', 1), r"JointModelFreeFlyer; only revolute"),
    ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;'
     '&a;&a;&a;"><!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;"><!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;'
     '&c;"><!ENTITY e "&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;"><!ENTITY f "&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;">'
     ']><robot name="&f;&f;&f;&f;&f;&f;&f;&f;&f;"><link name="a"/></robot>', r"amplification"),
    ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
     '<robot name="&x;"><link name="a"/></robot>', r"external entity"),
])
def test_bad_urdf_strings_are_refused_with_the_cause(text, match):
    with pytest.raises(robocal.UrdfError, match=match):
        robocal.load_robot(urdf_string=text)


def test_urdf_from_a_string_matches_the_file(tmp_path):
    path = tmp_path / "two.urdf"
    path.write_text(GOOD)
    a, b = robocal.load_robot(path), robocal.load_robot(urdf_string=GOOD)
    assert b.urdf_path is None and b.name == "two" and a.joint_names == b.joint_names
    q = [0.3, -0.7]
    np.testing.assert_allclose(a.tool_point_positions(q), b.tool_point_positions(q), atol=0)
    # closed form of the 2R chain: p = (cos q1 + 0, sin q1) with a 1 m link
    np.testing.assert_allclose(b.tool_point_positions(q)[0], [math.cos(0.3), math.sin(0.3), 0],
                               atol=1e-12)
    with pytest.raises(InvalidInput, match="either source or urdf_string"):
        robocal.load_robot(path, urdf_string=GOOD)
    with pytest.raises(InvalidInput, match="urdf_string="):
        robocal.load_robot(GOOD)


@pytest.mark.parametrize("encode", [
    lambda t: codecs.BOM_UTF8 + t.encode(),
    lambda t: t.encode("utf-16"),
    lambda t: ('<?xml version="1.0" encoding="ISO-8859-1"?>\n' + t.replace("two", "tw\xe9"))
    .encode("latin-1"),
])
def test_urdf_encodings_that_say_what_they_are_are_read(tmp_path, encode):
    path = tmp_path / "r.urdf"
    path.write_bytes(encode(GOOD))
    assert robocal.load_robot(path).joint_names == ("j1", "j2")


@pytest.mark.parametrize("data, match", [
    (GOOD.replace("two", "tw\xe9").encode("latin-1"), r"not UTF-8 text: byte 0xe9 at byte offset 15 "
                                                     r"\(line 1, column 16\)"),
    (b"\x89PNG\r\n\x1a\n" + bytes(100), r"is a PNG image"),
    (b"<robot>\x00</robot>", r"binary file.*NUL byte at byte offset 7"),
])
def test_urdf_files_that_are_not_text_are_named(tmp_path, data, match):
    path = tmp_path / "r.urdf"
    path.write_bytes(data)
    with pytest.raises(RobocalError, match=match):
        robocal.load_robot(path)


def test_robot_sources_blame_the_right_thing(tmp_path, monkeypatch):
    xml = tmp_path / "arm.xml"
    xml.write_text(GOOD)
    assert robocal.load_robot(str(xml)).urdf_path == xml.resolve()  # a .xml file, not a name
    plain = tmp_path / "arm"
    plain.write_text(GOOD)
    monkeypatch.chdir(tmp_path)  # an existing file without extension is a file too
    assert robocal.load_robot("arm").name == "arm"
    with pytest.raises(InputFileNotFound, match=r"file not found: .*nope\.xml"):
        robocal.load_robot(str(tmp_path / "nope.xml"))
    with pytest.raises(InputFileNotFound, match="file not found: sub/none"):
        robocal.load_robot("sub/none")
    with pytest.raises(robocal.UrdfError, match="is a folder"):
        robocal.load_robot(tmp_path)
    with pytest.raises(InvalidInput, match="File name too long"):
        robocal.load_robot("x" * 5000 + ".urdf")
    for bad in (3, None, 1.5, ["ur5"]):
        with pytest.raises(InvalidInput, match="robot name or a URDF path"):
            robocal.load_robot(bad)
    with pytest.raises(robocal.RobotNotFound, match="unknown robot 'ur11'"):
        robocal.load_robot("ur11")


def test_joint_given_as_tool_frame_says_it_is_a_joint(ur10):
    with pytest.raises(robocal.FrameNotFound, match=r"'wrist_3_joint' is a joint, not a link.*tool0"):
        robocal.load_robot("ur10", tool_frame="wrist_3_joint")
    with pytest.raises(robocal.FrameNotFound, match="unknown frame"):
        robocal.load_robot("ur10", tool_frame=7)


def test_urdfdom_errors_reach_the_message_and_not_the_terminal(capfd):
    with pytest.raises(robocal.UrdfError, match="does not specify limits"):
        robocal.load_robot(urdf_string=GOOD.replace(
            '<limit lower="-1" upper="1" effort="1" velocity="1"/>', "", 1))
    assert "Error:" not in capfd.readouterr().err


@pytest.mark.parametrize("count", [-1, 2.5, True, "3", None, np.float64(2)])
def test_random_configurations_refuses_bad_counts(planar, count):
    with pytest.raises(InvalidInput, match=r"count .* integer >= 0"):
        planar.random_configurations(count, np.random.default_rng(0))
    with pytest.raises(InvalidInput, match="numpy.random.Generator"):
        planar.random_configurations(2, 0)
    assert planar.random_configurations(0, np.random.default_rng(0)).shape == (0, 2)


@pytest.mark.parametrize("points", ["abc", [[0, 0]], [[0, 0, np.nan]], [[1j, 0, 0]], [[[0, 0, 0]]], [],
                                    [[1e300, 0, 0]], [[0, 0, np.inf]]])
def test_bad_tool_points_are_invalid_input(points):
    with pytest.raises(InvalidInput, match="tool_points"):
        robocal.load_robot("planar2r", tool_points=points)


def _mutations():
    """A valid URDF with one random edit: a slice cut, a character inserted, an attribute replaced."""
    cut = st.tuples(st.integers(0, len(GOOD)), st.integers(0, 40)).map(
        lambda t: GOOD[:t[0]] + GOOD[t[0] + t[1]:])
    insert = st.tuples(st.integers(0, len(GOOD)), st.text(min_size=1, max_size=5)).map(
        lambda t: GOOD[:t[0]] + t[1] + GOOD[t[0]:])
    value = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=8))
    attr = st.tuples(st.sampled_from(['"0 0 1"', '"1 0 0"', '"-1"', '"1"', '"base"', '"l1"']),
                     value).map(lambda t: GOOD.replace(t[0], f'"{t[1]}"', 1))
    return st.one_of(cut, insert, attr)


@FAST
@given(_mutations())
def test_mutated_urdf_loads_or_raises_a_robocal_error(text):
    try:
        robot = robocal.load_robot(urdf_string=text)
    except RobocalError:
        return
    q = robot.random_configurations(3, np.random.default_rng(0))
    for qi in q:  # whatever loaded is a usable chain
        assert np.all(np.isfinite(robot.tool_point_positions(qi)))


@FAST
@given(st.binary(max_size=300))
def test_random_bytes_as_urdf_raise_a_robocal_error(data):
    with pytest.raises(RobocalError):
        robocal.load_robot(urdf_string=data)


# -- reading text files -------------------------------------------------------------------------
def test_read_text_file_errors(tmp_path):
    with pytest.raises(InputFileNotFound, match=r"file not found: .*missing\.toml"):
        read_text_file(tmp_path / "missing.toml", "scenario file")
    with pytest.raises(RobocalError, match="is a folder"):
        read_text_file(tmp_path, "scenario file")
    with pytest.raises(RobocalError, match="cannot read scenario file"):
        read_text_file("a\x00b", "scenario file")
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * 2000)
    with pytest.raises(RobocalError, match="at most"):
        read_text_file(big, "scenario file", max_bytes=1000)
    locked = tmp_path / "locked.toml"
    locked.write_text("a = 1")
    locked.chmod(0)
    if not os.access(locked, os.R_OK):  # root reads anything
        with pytest.raises(RobocalError, match="cannot read"):
            read_text_file(locked, "scenario file")


def test_latin1_comment_is_named_with_line_and_column(tmp_path):
    path = tmp_path / "s.toml"
    path.write_bytes("[robot]\n# caf\xe9\nsource = 'planar2r'\n".encode("latin-1"))
    with pytest.raises(RobocalError, match=r"s\.toml is not UTF-8 text: byte 0xe9 at byte offset 13 "
                                           r"\(line 2, column 6\).*save the file as UTF-8"):
        read_text_file(path, "scenario file")


@FAST
@given(st.text(max_size=200), st.booleans())
def test_utf8_with_or_without_bom_round_trips(text, bom):
    data = (codecs.BOM_UTF8 if bom else b"") + text.encode("utf-8")
    if "\x00" in text or text.startswith("\ufeff"):
        return
    try:
        assert decode_text(data, "x") == text
    except RobocalError as err:  # only a text that starts like a binary signature
        assert "not a text file" in str(err)


@FAST
@given(st.binary(max_size=200))
def test_any_bytes_decode_or_raise_a_robocal_error(data):
    try:
        out = decode_text(data, "plan file p.json")
    except RobocalError as err:
        assert "p.json" in str(err)
    else:
        assert isinstance(out, str)


# -- writing files ------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", [0o600, 0o640, 0o755])
def test_write_atomic_keeps_the_mode(tmp_path, mode):
    path = tmp_path / "plan.json"
    path.write_text("old")
    path.chmod(mode)
    write_atomic(path, "new")
    assert path.read_text() == "new" and stat.S_IMODE(path.stat().st_mode) == mode
    fresh = write_atomic(tmp_path / "fresh.json", b"x")
    assert stat.S_IMODE(fresh.stat().st_mode) == 0o644
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fresh.json", "plan.json"]  # no tmp left


def test_check_output_refuses_inputs_and_other_kinds(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text("x")
    plan = tmp_path / "p.json"
    plan.write_text("{}")
    link = tmp_path / "link.json"
    link.symlink_to(plan)
    hard = tmp_path / "hard.json"
    os.link(plan, hard)
    before = digest([scenario, plan])
    for out, inputs, kind, match in [
        (scenario, [scenario], "plan", "also an input"),
        (plan, [scenario, plan], "html", "also an input"),
        (link, [plan], "plan", "also an input"),
        (hard, [plan], "plan", "also an input"),
        (tmp_path / "." / "p.json", [plan], "plot", "also an input"),
        (scenario, [], "plan", r"exists and is not a plan file .*\.json"),
        (scenario, [], "plot", r"not a plot file"),
        (tmp_path, [], "plan", "is a folder"),
        (tmp_path / "no" / "p.json", [], "plan", "does not exist"),
    ]:
        with pytest.raises(RobocalError, match=match):
            check_output(out, inputs=inputs, kind=kind, option="-o")
    assert digest([scenario, plan]) == before
    assert check_output(tmp_path / "new.json", inputs=[scenario, None], kind="plan").name == "new.json"
    assert check_output(plan, inputs=[scenario], kind="plan") == plan  # a plan may replace a plan


@pytest.mark.parametrize("name, fmt", [("a.png", "png"), ("a.PDF", "pdf"), ("dir.x/a.svg", "svg")])
def test_plot_format_follows_the_extension(name, fmt):
    assert plot_format(name) == fmt


@pytest.mark.parametrize("name", ["a.toml", "a.jpg", "a", "a.png.bak", ".png"])
def test_plot_format_refuses_other_extensions(name):
    with pytest.raises(RobocalError, match=r"\.png, \.pdf or \.svg"):
        plot_format(name)


def test_sibling_path():
    assert sibling_path("out/plan.json", "interrupted") == Path("out/plan.interrupted.json")
    assert sibling_path("plan", "interrupted") == Path("plan.interrupted")


# -- numbers ------------------------------------------------------------------------------------
@FAST
@given(st.one_of(st.floats(), st.integers(), st.booleans(), st.text(max_size=4), st.none(),
                 st.lists(st.floats(), max_size=2)))
def test_numeric_checks_accept_finite_numbers_only(value):
    finite = (isinstance(value, (int, float)) and not isinstance(value, bool)
              and math.isfinite(value))
    try:
        x = check_finite_number(value, "[cell] floor_z")
    except InvalidInput as err:
        assert not finite and "[cell] floor_z" in str(err)
    else:
        assert finite and x == float(value)


@pytest.mark.parametrize("value, match", [
    (float("nan"), "got NaN"), (float("inf"), "must be finite"), (-1.0, "> 0"), (0.0, "> 0"),
    (True, "must be a number"), ("1e-4", "must be a number"), (1e300, r"outside the supported range"),
    (1e-300, r"outside the supported range \[1e-09, 1\] m"),
])
def test_check_positive_names_the_key_and_range(value, match):
    with pytest.raises(InvalidInput, match=r"\[calibration\] sigma.*" + match):
        check_positive(value, "[calibration] sigma", minimum=1e-9, maximum=1.0, unit="m")


def test_check_count_and_vector_edges():
    with pytest.raises(InvalidInput, match="more than the supported 100"):
        check_count(101, "[planner] candidates", maximum=100)
    for bad in (1.0, True, "3", -1):
        with pytest.raises(InvalidInput, match="integer >= 0"):
            check_count(bad, "seed", minimum=0)
    with pytest.raises(InvalidInput, match=r"q contains NaN .* index \[\[1\]\]"):
        check_vector([0, np.nan], 2, "q")
    with pytest.raises(InvalidInput, match="numeric"):
        check_vector("01", 2, "q")
    with pytest.raises(InvalidInput, match="numeric"):
        check_vector([10**400, 0], 2, "q")


# -- the launcher -------------------------------------------------------------------------------
def test_launcher_exit_codes_in_process(capsys):
    def boom(argv):
        raise ZeroDivisionError("division by zero")

    assert _launch.main(["plan", "x"], command=boom) == 1
    err = capsys.readouterr().err
    assert "robocal: internal error: ZeroDivisionError" in err and "please report" in err
    assert "--debug" in err and "Traceback" not in err and err.count("\n") == 1
    assert _launch.main(["--debug", "plan"], command=boom) == 1
    assert "Traceback" in capsys.readouterr().err

    def bad(argv):
        raise robocal.ScenarioError("[robot] source is missing")

    assert _launch.main([], command=bad) == 2
    assert capsys.readouterr().err == "robocal: error: [robot] source is missing\n"

    def interrupted(argv):
        raise KeyboardInterrupt

    assert _launch.main([], command=interrupted) == 130
    assert capsys.readouterr().err == "robocal: interrupted\n"
    seen = []
    assert _launch.main(["a", "--debug", "--", "--debug"], command=lambda argv: seen.append(argv)) == 0
    assert seen == [["a", "--", "--debug"]]
    assert _launch.main([], command=lambda argv: sys.exit(2)) == 2
    closed = []
    _launch.on_shutdown(lambda: closed.append(1))
    assert _launch.main([], command=boom) == 1 and closed == [1]  # cleanup runs on every path


def test_broken_pipe_is_quiet():
    proc = subprocess.Popen([sys.executable, "-m", "robocal", "robots"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    shell = subprocess.Popen(f"{sys.executable} -m robocal robots | head -1", shell=True, cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    closed = subprocess.Popen(f"{sys.executable} -m robocal robots >&-", shell=True, cwd=ROOT,
                              stderr=subprocess.PIPE, text=True)
    full = subprocess.Popen([sys.executable, "-m", "robocal", "robots"], cwd=ROOT, text=True,
                            stdout=open("/dev/full", "w"), stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the first line
    err = proc.stderr.read().decode()
    assert proc.wait(60) == 0 and "Traceback" not in err and "BrokenPipe" not in err, err
    out, err = shell.communicate(timeout=60)
    assert out.startswith("name") and err == "", err
    _, err = closed.communicate(timeout=60)
    assert closed.returncode == 0 and err == "", err  # no stdout at all: nothing to say
    _, err = full.communicate(timeout=60)
    assert full.returncode == 2 and err == "robocal: error: cannot write or read (standard output or a " \
        "file): No space left on device\n", err


_SLOW = textwrap.dedent("""
    import sys, time
    from robocal import _launch
    _launch.on_shutdown(lambda: print("server closed", file=sys.stderr, flush=True))
    def command(argv):
        print("ready", flush=True)
        time.sleep(60)
    sys.exit(_launch.main([], command=command))
""")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_signals_during_a_command_run_cleanup_and_exit_130(signum):
    proc = subprocess.Popen([sys.executable, "-c", _SLOW], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "ready\n"
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and err == "robocal: interrupted\nserver closed\n", err


def test_import_robocal_loads_neither_numpy_nor_pinocchio():
    out = subprocess.run([sys.executable, "-c", "import sys, robocal; print(sorted(m for m in "
                          "('numpy', 'pinocchio', 'scipy') if m in sys.modules))"],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "[]", out


@pytest.mark.parametrize("delay", [0.15, 0.3, 0.6])  # earlier, Python itself is starting up
def test_ctrl_c_during_the_imports(delay):
    proc = subprocess.Popen([sys.executable, "-m", "robocal", "robots"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode in (0, 130) and "Traceback" not in err, err  # 0: it finished first
    if proc.returncode == 130:
        assert err.strip().splitlines()[-1] == "robocal: interrupted"


def test_an_error_caused_by_the_interrupt_is_an_interruption(capsys):
    """A KeyboardInterrupt that the code it hit turned into another error (a compiled module's
    import says "ImportError: initialization failed") exits 130 with the one line; the same
    error without a signal is an internal error."""
    from robocal import _launch

    def interrupted_import(argv):
        _launch._state["signalled"] += 1  # what the signal handler records
        raise ImportError("initialization failed")

    def failed_import(argv):
        raise ImportError("initialization failed")

    with launcher_restored():
        assert _launch.main([], command=interrupted_import) == 130
    assert capsys.readouterr().err.strip() == "robocal: interrupted"
    with launcher_restored():
        assert _launch.main([], command=failed_import) == 1
    assert "internal error: ImportError" in capsys.readouterr().err


@pytest.mark.parametrize("forget", [True, False])
def test_a_caught_interrupt_in_compiled_code_does_not_kill_the_process_at_exit(tmp_path, forget):
    """CPython notes a KeyboardInterrupt raised in code run by PyRun_String as unhandled even
    when it is caught, and a ``python -m`` program then kills itself with SIGINT at exit
    (status -2): the launcher clears the note, so the status is the one it returns."""
    (tmp_path / "interrupted_program.py").write_text(textwrap.dedent(f"""
        import ctypes, sys
        from robocal import _launch
        ctypes.pythonapi.PyRun_SimpleString(b"raise KeyboardInterrupt")  # noted, and caught
        if {forget}:
            _launch._forget_unhandled_interrupt()
        sys.exit(130)
    """))
    proc = subprocess.run([sys.executable, "-m", "interrupted_program"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == (130 if forget else -signal.SIGINT), proc.stderr


# -- command line cases in this area ------------------------------------------------------------
def _scenario(tmp_path, name: str, source: str, frame: str = "tool") -> Path:
    text = Path(ROOT / "scripts/examples/paper_2r_one.toml").read_text()
    text = text.replace('source = "planar2r"', f"source = {source!r}").replace(
        'tool_frame = "tool"', f"tool_frame = {frame!r}")
    for key, small in (("candidates = 128", "candidates = 8"), ("force_directions = 24",
                       "force_directions = 4"), ("nodes = 61", "nodes = 5")):
        text = text.replace(key, small)  # a quick plan: these tests are about the inputs
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def test_cli_robot_sources(tmp_path, cli):
    urdf = robocal.load_robot("planar2r").urdf_path
    (tmp_path / "arm.xml").write_bytes(Path(urdf).read_bytes())
    missing = _scenario(tmp_path, "missing", str(tmp_path / "nope.urdf"))
    xml = _scenario(tmp_path, "xml", str(tmp_path / "arm.xml"))
    joint = _scenario(tmp_path, "joint", "planar2r", frame="joint2")
    (a, _, err_a), (b, _, err_b), (c, _, err_c) = run_cli(
        cli,
        (["plan", missing, "-q", "-o", tmp_path / "a.json"], [missing]),
        (["plan", xml, "-q", "-o", tmp_path / "b.json"], [xml, tmp_path / "arm.xml"]),
        (["plan", joint, "-q", "-o", tmp_path / "c.json"], [joint]),
    )
    assert a == 2 and "file not found" in err_a and "unknown robot" not in err_a, err_a
    assert b == 0 and (tmp_path / "b.json").is_file(), err_b
    assert c == 2 and "is a joint, not a link" in err_c, err_c


def test_cli_unknown_command_and_bad_options(tmp_path, cli):
    for args in (["robotz"], ["plan"], ["plan", str(tmp_path / "none.toml")], ["--no-such-flag"]):
        status, _, err = cli(args)  # and no traceback
        assert status == 2 and err.strip(), args
    status, out, _ = cli(["--version"])
    assert status == 0 and out.startswith("robocal ")


# -- outputs, silent wrong results, numbers, unbounded work: the command line ----------------------
@pytest.fixture(scope="module")
def cell(tmp_path_factory, cli):
    """A quick 2R scenario, its URDF copied beside it, a candidates file and a complete plan."""
    tmp = tmp_path_factory.mktemp("cell")
    urdf = tmp / "arm.urdf"
    urdf.write_bytes(Path(robocal.load_robot("planar2r").urdf_path).read_bytes())
    scenario = _scenario(tmp, "s", "arm.urdf")
    (tmp / "poses.csv").write_text("joint1,joint2\n0.1,0.2\n0.5,-1\n1,1\n-1,0.5\n0.3,0.9\n")
    pool = tmp / "pool.toml"
    pool.write_text(scenario.read_text().replace("candidates = 8", 'candidates_file = "poses.csv"'))
    plan = tmp / "plan.json"
    (status, _, err), = run_cli(cli, (["plan", scenario, "-q", "-o", plan], [scenario, urdf]))
    assert status == 0, err
    (tmp / "notes.txt").write_text("my notes")
    return tmp, scenario, urdf, pool, plan


def test_cli_outputs_never_replace_an_input_or_another_kind(cell, cli):
    tmp, scenario, urdf, pool, plan = cell
    inputs = [scenario, urdf, pool, tmp / "poses.csv", plan, tmp / "notes.txt"]
    cases = [
        (["plan", scenario, "-q", "-o", scenario], "also an input"),
        (["plan", scenario, "-q", "-o", urdf], "also an input"),
        (["plan", pool, "-q", "-o", tmp / "poses.csv"], "also an input"),
        (["plan", scenario, "-q", "-o", tmp / "notes.txt"], "not a plan file"),
        (["plan", scenario, "-q", "-o", tmp / "none" / "p.json"], "does not exist"),
        (["view", plan, "--html", plan], "also an input"),
        (["view", plan, "--html", scenario], "not a html file"),
        (["plot", plan, "-o", plan], r"\.png, \.pdf or \.svg"),
        (["plot", plan, "-o", scenario], r"\.png, \.pdf or \.svg"),
        (["plot", plan, "-o", tmp / "x.jpg"], r"\.png, \.pdf or \.svg"),
        (["plot", plan, "--compare", tmp / "p2.png", "-o", tmp / "p2.png"], "also an input"),
    ]
    (tmp / "p2.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    results = run_cli(cli, *[(args, inputs + [tmp / "p2.png"]) for args, _ in cases])
    for (args, match), (status, _, err) in zip(cases, results):
        assert status == 2 and err.count("\n") == 1, (args, err)
        assert re.search(match, err), (args, err)
    assert not (tmp / "x.jpg").exists()


def test_cli_plot_writes_the_format_its_extension_names(cell, cli):
    tmp, _, _, _, plan = cell
    results = run_cli(cli, *[(["plot", plan, "-o", tmp / f"e.{ext}"], [plan])
                             for ext in ("png", "pdf", "svg")])
    assert [r[0] for r in results] == [0, 0, 0], results
    assert (tmp / "e.png").read_bytes().startswith(b"\x89PNG")
    assert (tmp / "e.pdf").read_bytes().startswith(b"%PDF")
    assert b"<svg" in (tmp / "e.svg").read_bytes()[:400]


def test_cli_replacing_a_plan_keeps_its_mode_and_an_interrupted_run_writes_beside(cell, cli):
    tmp, scenario, urdf, _, plan = cell
    out = tmp / "again.json"
    out.write_bytes(plan.read_bytes())
    out.chmod(0o600)
    (status, _, err), = run_cli(cli, (["plan", scenario, "-q", "-o", out], [scenario, urdf]))
    assert status == 0 and stat.S_IMODE(out.stat().st_mode) == 0o600, err
    # a slow run interrupted by Ctrl-C: the complete plan stays, the partial one goes beside it
    slow = tmp / "slow.toml"
    slow.write_text(scenario.read_text().replace("force_directions = 4", "force_directions = 40000"))
    complete = out.read_bytes()
    proc = subprocess.Popen([sys.executable, "-m", "robocal", "plan", slow, "-q", "-o", out], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(5)
    proc.send_signal(signal.SIGINT)
    stdout, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert out.read_bytes() == complete  # never replaced by an interrupted plan
    beside = tmp / "again.interrupted.json"
    if beside.exists():  # interrupted during the search: the best plan so far, beside
        assert f"the interrupted one is written beside it to {beside}" in stdout
        assert json.loads(beside.read_text())["search"]["interrupted"] is True


def test_plan_output_destination(tmp_path):
    from robocal.plan_output import destination, kept_message

    out = tmp_path / "p.json"
    assert destination(out, interrupted=True) == out  # nothing to keep
    out.write_text(json.dumps({"search": {"interrupted": True}}))
    assert destination(out, interrupted=True) == out  # an interrupted plan may replace another
    out.write_text(json.dumps({"search": {"interrupted": False}}))
    assert destination(out, interrupted=True) == tmp_path / "p.interrupted.json"
    assert destination(out, interrupted=False) == out
    out.write_text("not json")
    assert destination(out, interrupted=True) == tmp_path / "p.interrupted.json"
    assert kept_message(out, out) is None
    assert "is kept" in kept_message(out, tmp_path / "p.interrupted.json")


def _edit(tmp, scenario, name, old, new):
    path = tmp / f"{name}.toml"
    text = scenario.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new))
    return path


def test_cli_silent_wrong_results_are_refused_or_stated(cell, cli):
    tmp, scenario, urdf, _, plan = cell
    registered = _scenario(tmp, "registered", "planar2r")  # its robot.toml says 100 N
    over = _edit(tmp, registered, "over", "force_max = 100.0", "force_max = 500.0")
    allowed = _edit(tmp, registered, "allowed", "force_max = 100.0",
                    "force_max = 500.0\nforce_limit_override = true")
    data = json.loads(plan.read_text())
    data["experiments"][0]["q"] = [5.0, 0.1]  # outside [-pi, pi]
    outside = tmp / "outside.json"
    outside.write_text(json.dumps(data))
    ur5 = tmp / "ur5.json"
    ur5.write_text(json.dumps({"format": "robocal.plan/1", "robot": {"source": "ur5"},
                               "experiments": [{"q": [0.1 * k + j for j in range(6)]}
                                               for k in range(8)]}))
    ur10 = tmp / "ur10.toml"
    ur10.write_text('[robot]\nsource = "ur10"\n[calibration]\nmodel = "geometric"\nsigma = 1e-4\n'
                    'experiments = 8\n[[test_poses]]\nq = [0.1, -1.0, 1.0, 0.2, 0.3, 0.4]\n')
    other_frame = _edit(tmp, scenario, "points", "tool_frame = 'tool'",  # a second tool point
                        "tool_frame = 'tool'\ntool_points = [[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]]")
    results = run_cli(
        cli,
        (["plan", over, "-q", "-o", tmp / "over.json"], [over, urdf]),
        (["plan", allowed, "-q", "-o", tmp / "allowed.json"], [allowed, urdf]),
        (["view", outside, "--html", tmp / "outside.html"], [outside]),
        (["evaluate", ur10, ur5], [ur10, ur5]),
        (["evaluate", other_frame, plan], [other_frame, plan]),
    )
    (a, _, err_a), (b, _, err_b), (c, _, err_c), (d, _, err_d), (e, out_e, err_e) = results
    assert a == 2 and "above the 100 N limit of robot" in err_a and "force_limit_override" in err_a
    assert b == 0 and json.loads((tmp / "allowed.json").read_text())["force_limit_override"] is True
    assert c == 2 and "outside the limits of joint 'joint1'" in err_c and not (tmp / "outside.html").exists()
    assert d == 2 and "made for robot 'ur5'" in err_d and "'ur10'" in err_d, err_d
    assert e == 0 and "note: the plan differs from the scenario: tool points" in out_e, err_e


@pytest.mark.parametrize("old, new, match", [
    ("sigma = 1.0e-4", "sigma = 1e300", r"\[calibration\] sigma \(m\) = 1e\+300 m is outside the "
                                       r"supported range \[1e-09, 1\] m"),
    ("sigma = 1.0e-4", "sigma = 1e-300", r"sigma \(m\) = 1e-300 m is outside the supported range"),
    ("force_max = 100.0", "force_max = 1e-300", r"force_max \(N\) = 1e-300 N is outside the "
                                               r"supported range \[0.001, 1e\+07\] N"),
    ("seed = 0", "seed = 0\n[cell]\nfloor_z = nan", r"\[cell\] floor_z must be a number, got NaN"),
    ("seed = 0", "seed = 0\n[cell]\nfloor_z = 0.0\nclearance = inf", r"\[cell\] clearance must be finite"),
    ("candidates = 8", "candidates = 50000000", r"memory .* lower \[planner\] candidates \(now 50000000\)"),
    ("force_directions = 4", "force_directions = 100000000", r"lower \[planner\] candidates \(now 8\) "
                                                            r"or force_directions \(now 100000000\)"),
])
def test_cli_numbers_at_the_edges_and_absurd_effort_get_a_range_error(cell, cli, old, new, match):
    tmp, scenario, urdf, _, _ = cell
    path = _edit(tmp, scenario, f"edge{abs(hash(new))}", old, new)
    t = time.perf_counter()
    (status, _, err), = run_cli(cli, (["plan", path, "-q", "-o", tmp / "edge.json"], [path, urdf]))
    assert status == 2 and re.search(match, err), err
    assert time.perf_counter() - t < 60  # refused up front, not after gigabytes


def test_cli_encodings_and_binary_files(cell, cli):
    tmp, scenario, urdf, _, plan = cell
    text = scenario.read_text()
    latin = tmp / "latin.toml"
    latin.write_bytes(("# caf\xe9\n" + text).encode("latin-1"))
    bom = tmp / "bom.toml"
    bom.write_bytes(codecs.BOM_UTF8 + text.encode())
    png = tmp / "png.toml"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(40))
    binary = tmp / "bin.json"
    binary.write_bytes(bytes(range(256)))
    bom_plan = tmp / "bomplan.json"
    bom_plan.write_bytes(codecs.BOM_UTF8 + plan.read_bytes())
    inputs = [latin, bom, png, binary, bom_plan, urdf]
    results = run_cli(
        cli,
        (["plan", latin, "-q", "-o", tmp / "l.json"], inputs),
        (["plan", bom, "-q", "-o", tmp / "b.json"], inputs),
        (["plan", png, "-q", "-o", tmp / "p.json"], inputs),
        (["view", binary, "--html", tmp / "b.html"], inputs),
        (["plot", binary, "-o", tmp / "b.png"], inputs),
        (["evaluate", scenario, binary], inputs),
        (["plot", bom_plan, "-o", tmp / "bom.png"], inputs),
    )
    statuses = [r[0] for r in results]
    assert statuses == [2, 0, 2, 2, 2, 2, 0], results
    assert "not UTF-8 text: byte 0xe9 at byte offset 5 (line 1, column 6)" in results[0][2]
    assert "is a PNG image, not a text file" in results[2][2]
    assert all("binary file, not text" in r[2] for r in results[3:6])


def test_cli_quick_tour_compare_runs_as_written(cell, cli):
    tmp, scenario, urdf, _, plan = cell
    other = tmp / "other.json"
    (a, _, err_a), = run_cli(cli, (["plan", scenario, "-q", "--criterion", "D", "-o", other],
                                   [scenario, urdf]))
    assert a == 0 and json.loads(other.read_text())["criterion"] == "D", err_a
    (b, out_b, err_b), = run_cli(cli, (["plot", plan, "--compare", other, "-o", tmp / "errors.png"],
                                  [plan, other]))
    assert b == 0 and "2 curve(s)" in out_b, err_b
    (c, _, err_c), = run_cli(cli, (["plan", scenario, "-q", "--criterion", "T"], [scenario, urdf]))
    assert c == 2 and "invalid choice: 'T'" in err_c


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_view_closes_the_meshcat_server_on_sigterm_and_sighup(cell, signum):
    import socket

    _, _, _, _, plan = cell
    proc = subprocess.Popen([sys.executable, "-m", "robocal", "view", plan, "--no-browser"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    port = None
    for _ in range(50):
        found = re.search(r"http://127\.0\.0\.1:(\d+)", proc.stdout.readline())
        if found:
            port = int(found.group(1))
            break
    assert port is not None
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and "Traceback" not in err, err
    time.sleep(0.5)
    with socket.socket() as s, pytest.raises(OSError):
        s.connect(("127.0.0.1", port))  # nobody listens any more


# -- scenario and plan files: property-based ------------------------------------------------------
_SCENARIO = (ROOT / "scripts/examples/paper_2r_one.toml").read_text().replace(
    "candidates = 128", "candidates = 4").replace("nodes = 61", "nodes = 3")


def _scenario_mutations():
    cut = st.tuples(st.integers(0, len(_SCENARIO)), st.integers(1, 30)).map(
        lambda t: _SCENARIO[:t[0]] + _SCENARIO[t[0] + t[1]:])
    value = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(
        lambda x: "nan" if x != x else "inf" if x == math.inf else "-inf" if x == -math.inf
        else repr(x)), st.integers(-10**20, 10**20).map(str),
        st.sampled_from(['"x"', "true", "[]", "[1, 2]", "{}", '"planar2r"', "[[0.0, 0.0, 0.0]]"]))
    key = st.sampled_from(["sigma", "force_max", "experiments", "seed", "candidates",
                           "force_directions", "nodes", "start", "wrench", "ik_seed", "source",
                           "tool_frame", "model", "criterion"])
    edit = st.tuples(key, value).map(lambda t: re.sub(rf"(?m)^{t[0]} = .*$", f"{t[0]} = {t[1]}",
                                                     _SCENARIO, count=1))
    return st.one_of(cut, edit)


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(_scenario_mutations())
def test_mutated_scenarios_load_or_raise_a_robocal_error(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fz") / "s.toml"
    path.write_text(text)
    try:
        scenario = robocal.load_scenario(path)
    except RobocalError as err:  # any other exception fails the test
        assert str(err).strip(), "a refusal says what was wrong"
    else:
        assert isinstance(scenario, robocal.Scenario)


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.dictionaries(st.sampled_from(["format", "robot", "experiments", "sigma", "test_poses",
                                        "predicted", "lower_bound", "criteria", "force_max"]),
                       st.recursive(st.one_of(st.none(), st.booleans(), st.floats(), st.integers(),
                                              st.text(max_size=5)),
                                    lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                            st.dictionaries(st.text(max_size=4),
                                                                            inner, max_size=3)),
                                    max_leaves=8)))
def test_random_plan_dicts_read_or_raise_a_scenario_error(data):
    base = {"format": "robocal.plan/1", "robot": {"source": "planar2r"},
            "experiments": [{"q": [0.1, 0.2]}]}
    for d in (data, {**base, **data}):
        try:
            plan = robocal.read_plan(d)
        except robocal.ScenarioError as err:  # any other exception fails the test
            assert str(err).strip(), "a refusal says what was wrong"
        else:
            assert isinstance(plan, robocal.PlanFile) and plan.experiment_count >= 1


def test_api_checks_joint_limits_and_ranges():
    """robocal.evaluate() and robocal.Problem() refuse configurations outside the joint limits and
    noise or force levels outside the supported ranges, naming the value (InvalidInput)."""
    s = robocal.load_scenario(ROOT / "scripts/examples/paper_2r_five.toml")
    p = s.problem
    outside = [[4.0, 0.0], [0.1, 0.2], [0.3, -1.0]]
    with pytest.raises(InvalidInput, match=r"experiments\[0\]\.q\[0\] = 4 is outside the limits of "
                                           r"joint 'joint1'"):
        robocal.evaluate(p.model, outside, None, p.test_q, p.test_wrench_world, p.sigma)
    with pytest.raises(InvalidInput, match=r"test_q\[1\]\[1\] = -4|test_q\[1\]\[1\] = -4 is outside"):
        robocal.Problem(p.model, p.sigma, [[0.1, 0.2], [0.1, -4.0]], np.zeros((2, 6)))
    for sigma in (1e300, 1e-300):
        with pytest.raises(InvalidInput, match=r"sigma \(m\) = .* outside the supported range"):
            robocal.Problem(p.model, sigma, p.test_q, p.test_wrench_world)
    with pytest.raises(InvalidInput, match=r"force_max \(N\) = 1e-300 N is outside"):
        robocal.PlannerOptions(experiments=2, force_max=1e-300)
