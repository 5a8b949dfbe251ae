"""The shop-floor outputs of a plan with hung weights: robot programs that name the mass to hang
(and pause to hang, swap, keep or remove it), the measurement sheet's ``mass`` column, and the
measurement reader that checks every line's force against the weight of its mass. Free-force
outputs keep their text."""

import json

import numpy as np
import pinocchio as pin
import pytest

import robocal
from robocal.cli import main
from robocal.identification import MeasurementFileError, read_measurements, write_measurements
from robocal.identification.measurements_file import parse_measurements
from robocal.identification.sheet import with_masses, write_sheet
from robocal.identification.simulate import perturbed_values, simulate_measurements
from robocal.loads import HungWeights, weight_wrench_world
from robocal.models import build_model
from robocal.models.gravity import G
from robocal.program import FORMATS, build_program, controller_for, fixed_order

MASSES = (50.0, 100.0, 20.0)
COM = (0.05, -0.02, 0.15)
# file order: hang 50, keep it, swap for 100, remove it, stay unloaded, hang 20
SEQUENCE = [50.0, 50.0, 100.0, 0.0, 0.0, 20.0]
SIGMA = 3e-5
TRACKER = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 2.0), np.array([3.0, -1.0, 0.5]))


def _weights_experiments(robot, masses, seed=0):
    """q (m, n) and the wrenches (m, 6) of ``masses`` hung at COM."""
    q = robot.random_configurations(len(masses), np.random.default_rng(seed))
    R = np.array([robot.transform_tool_to_world(x).rotation for x in q])
    return q, weight_wrench_world(R, masses, COM, robot.tool_points[0])


def _plan_data(robot, masses, seed=0, weights=True):
    q, w = _weights_experiments(robot, masses, seed)
    data = {"format": "robocal.plan/1",
            "robot": {"source": robot.name, "joint_names": list(robot.joint_names)},
            "measurement": "position",
            "experiments": [{"q": x.tolist(), "wrench": y.tolist()} for x, y in zip(q, w)]}
    if weights:
        data["loads"] = {"kind": "weights", "masses": list(MASSES), "load_com": list(COM)}
        for e, m in zip(data["experiments"], masses):
            e["mass"] = float(m)
    return data


def _write_plan(tmp_path, data, name="plan.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


@pytest.fixture(scope="module")
def kr270():
    return robocal.load_robot("kuka_kr270_r2700")


# -- programs ---------------------------------------------------------------------------------
LOAD_50 = "hang the 50 kg mass (its centre of mass at [0.050, -0.020, 0.150] m in the tool frame)"


def test_krl_names_the_mass_and_pauses_to_hang_keep_swap_and_remove_it(tmp_path, kr270, capsys):
    plan = _write_plan(tmp_path, _plan_data(kr270, SEQUENCE))
    out = tmp_path / "cal.src"
    assert main(["export", str(plan), "--format", "krl", "--file-order", "-o", str(out)]) == 0
    lines = out.read_text().splitlines()
    loads = [ln for ln in lines if ln.startswith("; load:")]
    assert loads[0] == f"; load: {LOAD_50}" and loads[1] == loads[0]
    assert loads[2].startswith("; load: hang the 100 kg mass (")
    assert loads[3] == loads[4] == "; load: no mass (unloaded)"
    assert [ln for ln in lines if ln.startswith("HALT")] == [
        "HALT ; hang the 50 kg mass, then restart",
        "HALT ; keep the 50 kg mass hung (unchanged), then restart",
        "HALT ; replace the 50 kg mass by the 100 kg mass, then restart",
        "HALT ; remove the 100 kg mass, then restart",          # experiment 5: nothing to do
        "HALT ; hang the 20 kg mass, then restart"]
    assert "apply" not in out.read_text()
    assert any(ln.startswith("; loads: hung weights of 50, 100, 20 kg") for ln in lines)
    # each pause follows the move to its pose, before the tracker's dwell
    k = lines.index("HALT ; remove the 100 kg mass, then restart")
    assert lines[k - 1].startswith("PTP") and lines[k + 1].startswith("WAIT SEC")
    # the joint targets are those of the plan
    back = FORMATS["krl"].read(out.read_text(), controller_for(kr270))
    q = np.array([e["q"] for e in json.loads(plan.read_text())["experiments"]])
    np.testing.assert_allclose(back[1:-1], q, atol=1e-5)
    assert main(["export", str(plan), "--format", "krl", "--file-order", "--no-pause",
                 "-o", str(out)]) == 0
    assert "HALT" not in out.read_text() and f"; load: {LOAD_50}" in out.read_text()


def test_csv_program_has_a_mass_column(tmp_path, kr270):
    plan = _write_plan(tmp_path, _plan_data(kr270, SEQUENCE))
    out = tmp_path / "cal.csv"
    assert main(["export", str(plan), "--format", "csv", "--file-order", "-o", str(out)]) == 0
    import csv

    rows = list(csv.DictReader(ln for ln in out.read_text().splitlines() if not ln.startswith("#")))
    measure = [r for r in rows if r["kind"] == "measure"]
    assert [float(r["mass_kg"]) for r in measure] == SEQUENCE
    assert [r["mass_kg"] for r in rows if r["kind"] == "home"] == ["", ""]
    assert measure[0]["load"] == LOAD_50 and measure[3]["load"] == "no mass (unloaded)"
    for r, m in zip(measure, SEQUENCE):  # the wrench columns stay: the weight of the mass
        assert float(r["fz_N"]) == pytest.approx(-m * G, abs=5e-4)


@pytest.mark.parametrize("fmt_name, robot_name, pauses", [
    ("rapid", "abb_irb6700_200_260",
     ['    TPWrite "Hang the 50 kg mass (experiment 1), then restart";',
      '    TPWrite "Keep the 50 kg mass hung (unchanged) (experiment 2), then restart";',
      '    TPWrite "Replace the 50 kg mass by the 100 kg mass (experiment 3), then restart";',
      '    TPWrite "Remove the 100 kg mass (experiment 4), then restart";',
      '    TPWrite "Hang the 20 kg mass (experiment 6), then restart";']),
    ("urscript", "ur10",
     ['  popup("Hang the 50 kg mass (experiment 1), then continue", title="robocal", '
      'blocking=True)',
      '  popup("Keep the 50 kg mass hung (unchanged) (experiment 2), then continue", '
      'title="robocal", blocking=True)',
      '  popup("Replace the 50 kg mass by the 100 kg mass (experiment 3), then continue", '
      'title="robocal", blocking=True)',
      '  popup("Remove the 100 kg mass (experiment 4), then continue", title="robocal", '
      'blocking=True)',
      '  popup("Hang the 20 kg mass (experiment 6), then continue", title="robocal", '
      'blocking=True)']),
    ("fanuc-ls", "fanuc_m710ic_50",
     ["!hang 50kg, then resume ;", "!keep 50kg hung, resume ;", "!swap 50kg for 100kg, resume ;",
      "!remove 100kg, then resume ;", "!hang 20kg, then resume ;"]),
])
def test_every_format_says_what_to_do_with_the_mass(fmt_name, robot_name, pauses):
    robot = robocal.load_robot(robot_name)
    conv = controller_for(robot)
    q, w = _weights_experiments(robot, SEQUENCE)
    order = fixed_order(q, robot, range(len(q)), controller=conv)
    program = build_program(q, w, order, conv, name="t", masses=SEQUENCE, load_com=COM)
    fmt = FORMATS[fmt_name]
    text = fmt.write(program)
    lines = text.splitlines()
    if fmt_name == "fanuc-ls":
        said = [ln.split(":  ", 1)[1] for ln in lines if ln.split(":  ", 1)[-1] in pauses]
        assert sum("PAUSE ;" in ln for ln in lines) == 5
        assert any(ln.endswith("!E1 mass 50kg ;") for ln in lines)
        assert any(ln.endswith("!E4 no mass ;") for ln in lines)
    else:
        said = [ln for ln in lines if ln.lstrip().startswith(("TPWrite", "popup"))]
        assert f"load: {LOAD_50}" in text and "load: no mass (unloaded)" in text
    assert said == pauses
    np.testing.assert_allclose(fmt.read(text, conv)[1:-1], q, atol=2e-5)  # printed digits
    quiet = build_program(q, w, order, conv, name="t", pause_for_load=False, masses=SEQUENCE,
                          load_com=COM)
    assert not any(word in fmt.write(quiet) for word in ("TPWrite", "popup(", "PAUSE ;"))


def test_build_program_refuses_half_given_or_bad_masses(kr270):
    conv = controller_for(kr270)
    q, w = _weights_experiments(kr270, SEQUENCE)
    order = fixed_order(q, kr270, range(len(q)), controller=conv)
    with pytest.raises(robocal.errors.InvalidInput, match="both the masses"):
        build_program(q, w, order, conv, masses=SEQUENCE)
    with pytest.raises(robocal.errors.InvalidInput, match="6 masses >= 0 in kg"):
        build_program(q, w, order, conv, masses=[-1.0] + SEQUENCE[1:], load_com=COM)


def test_free_force_outputs_keep_their_text(tmp_path, kr270):
    data = _plan_data(kr270, [0.0, 0.0], weights=False)
    data["experiments"][0]["wrench"] = [0.0, 100.0, 0.0, 0.0, 0.0, 0.0]
    data["experiments"][1]["wrench"] = [0.0] * 6
    plan = _write_plan(tmp_path, data)
    out = tmp_path / "p.src"
    assert main(["export", str(plan), "--format", "krl", "--file-order", "-o", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert [ln for ln in lines if ln.startswith(("; load", "HALT"))] == [
        "; load: apply 100.0 N along [+0.000, +1.000, +0.000] (world)",
        "HALT ; apply the load above, then restart",
        "; load: no load"]
    out = tmp_path / "p.csv"
    assert main(["export", str(plan), "--format", "csv", "--file-order", "-o", str(out)]) == 0
    head = [ln for ln in out.read_text().splitlines() if not ln.startswith("#")][0]
    assert head.endswith(",dwell_s,fx_N,fy_N,fz_N,mx_Nm,my_Nm,mz_Nm,load")
    sheet = tmp_path / "s.csv"
    write_sheet(plan, sheet)
    text = sheet.read_text().splitlines()
    assert text[1] == ("# For each line: move to the joint values, apply the wrench (N, N·m, "
                       "world axes at the working point),")
    assert text[5] == "experiment,repeat," + ",".join(kr270.joint_names) + \
        ",fx,fy,fz,mx,my,mz,target,x,y,z"
    assert text[6].endswith(",0.0,100.0,0.0,0.0,0.0,0.0,0,,,")


# -- the sheet and the reader -----------------------------------------------------------------
def test_sheet_has_the_mass_column_and_reads_back(tmp_path, kr270):
    plan = _write_plan(tmp_path, _plan_data(kr270, SEQUENCE))
    sheet = tmp_path / "sheet.csv"
    write_sheet(plan, sheet, repeats=2)
    text = sheet.read_text().splitlines()
    assert text[1].startswith("# For each line: move to the joint values, hang the mass given in "
                              "the mass column (kg, its centre of mass at [0.05, -0.02, 0.15] m")
    assert text[2].startswith("# (fx..mz are that mass's weight at the working point")
    header = text[6].split(",")
    assert header[8:16] == ["fx", "fy", "fz", "mx", "my", "mz", "mass", "target"]
    rows = [ln.split(",") for ln in text[7:]]
    assert [float(r[14]) for r in rows] == [m for m in SEQUENCE for _ in range(2)]
    # the operator fills in the tracker's readings: the lines read back, masses checked
    rng = np.random.default_rng(3)
    filled = [",".join(r[:-3] + [repr(float(x)) for x in rng.normal(size=3)]) for r in rows]
    sheet.write_text("\n".join(text[:7] + filled) + "\n")
    table = read_measurements(sheet, kr270, "position")
    np.testing.assert_array_equal(table.mass, [m for m in SEQUENCE for _ in range(2)])
    np.testing.assert_allclose(table.wrench_world[:, 2], -table.mass * G, rtol=1e-15)
    assert table.subset(np.arange(len(table)) >= 4).mass.tolist() == [100.0, 100.0] + [0.0] * 4 + \
        [20.0, 20.0]


def test_sheet_in_mm_deg_keeps_the_mass_in_kg(tmp_path, kr270):
    plan = _write_plan(tmp_path, _plan_data(kr270, SEQUENCE))
    sheet = tmp_path / "sheet.csv"
    write_sheet(plan, sheet, units="mm-deg")
    header = [ln for ln in sheet.read_text().splitlines() if not ln.startswith("#")][0]
    assert ",fz,mx,my,mz,mass,target,x_mm," in header


def _filled_lines(kr270, masses):
    """A measurement file text with hung masses (SI), from the writer."""
    q, w = _weights_experiments(kr270, masses)
    model = build_model(kr270, "geometric")
    table = simulate_measurements(model.apply(np.zeros(len(model.parameter_names))), q, w, SIGMA,
                                  np.random.default_rng(1))
    from robocal.identification.sheet import format_measurements

    return format_measurements(with_masses(table, masses), kr270.joint_kinds,
                               comments=("simulated",)).splitlines()


def _set(lines, line, column, value):
    head = lines[1].split(",")
    cells = lines[line].split(",")
    cells[head.index(column)] = value
    return lines[:line] + [",".join(cells)] + lines[line + 1:]


@pytest.mark.parametrize("column, value, message", [
    ("mass", "60.0", r"measurements, line 3: mass 60 kg, but the force fx, fy, fz is \[0, 0, "
                     r"-490.33\d\] N; the weight of that mass is \[0, 0, -588.399\] N"),
    ("mass", "0.0", r"line 3: mass 0 kg, but the force fx, fy, fz is \[0, 0, -490.33\d\] N; the "
                    r"weight of that mass is \[0, 0, 0\] N"),
    ("fz", "-490.3", r"line 3: mass 50 kg, but the force fx, fy, fz is \[0, 0, -490.3\] N"),
    ("fx", "1e-3", r"line 3: mass 50 kg, but the force fx, fy, fz is \[0.001, 0, -490.33\d\] N"),
    ("mass", "-50", r"line 3: column 'mass' holds '-50': give the mass hung at the tool in kg, a "
                    r"number >= 0 \(0 for an unloaded measurement\)"),
    ("mass", "heavy", r"line 3: column 'mass' holds 'heavy': give the mass hung at the tool in kg"),
    ("mass", "", r"line 3: column 'mass' holds '': give the mass"),
    ("mass", "nan", r"line 3: column 'mass' holds 'nan'"),
])
def test_a_mass_that_is_not_the_lines_weight_is_refused(kr270, column, value, message):
    lines = _filled_lines(kr270, [50.0, 0.0])
    assert parse_measurements("\n".join(lines), kr270).mass.tolist() == [50.0, 0.0]
    bad = _set(lines, 2, column, value)     # file line 3: the first data line
    with pytest.raises(MeasurementFileError, match=message):
        parse_measurements("\n".join(bad), kr270)


def test_the_weight_tolerance_is_relative_to_m_g(kr270):
    lines = _filled_lines(kr270, [50.0, 0.0])
    fz = -50.0 * G
    ok = _set(lines, 2, "fz", repr(fz * (1 + 5e-7)))
    assert parse_measurements("\n".join(ok), kr270).mass[0] == 50.0
    with pytest.raises(MeasurementFileError, match="mass 50 kg"):
        parse_measurements("\n".join(_set(lines, 2, "fz", repr(fz * (1 + 2e-6)))), kr270)
    ok = _set(lines, 3, "fz", "1e-10")                      # unloaded (line 4): 1e-9 N
    assert parse_measurements("\n".join(ok), kr270).mass[1] == 0.0
    with pytest.raises(MeasurementFileError, match="mass 0 kg"):
        parse_measurements("\n".join(_set(lines, 3, "fz", "1e-8")), kr270)


def test_mass_needs_the_force_columns_and_takes_kg_only(kr270):
    lines = _filled_lines(kr270, [50.0, 0.0])
    head = lines[1].split(",")
    keep = [k for k, c in enumerate(head) if c not in ("fx", "fy", "fz", "mx", "my", "mz")]
    cut = lines[:1] + [",".join(ln.split(",")[k] for k in keep) for ln in lines[1:]]
    with pytest.raises(MeasurementFileError, match=r"line 3: mass 50 kg, but the force fx, fy, fz "
                                                   r"is \[0, 0, 0\] N"):
        parse_measurements("\n".join(cut), kr270)
    kg = lines[:1] + [lines[1].replace(",mass,", ",mass_kg,")] + lines[2:]
    assert parse_measurements("\n".join(kg), kr270).mass.tolist() == [50.0, 0.0]
    grams = lines[:1] + [lines[1].replace(",mass,", ",mass_g,")] + lines[2:]
    with pytest.raises(MeasurementFileError, match="unit 'g' is not accepted for a mass; use "
                                                   "mass_kg"):
        parse_measurements("\n".join(grams), kr270)


def test_files_without_mass_read_as_before(kr270):
    lines = _filled_lines(kr270, [50.0, 0.0])
    k = lines[1].split(",").index("mass")
    cut = lines[:1] + [",".join(c for j, c in enumerate(ln.split(",")) if j != k)
                       for ln in lines[1:]]
    table = parse_measurements("\n".join(cut), kr270)
    assert table.mass is None and table.wrench_world[0, 2] == -50.0 * G


# -- the whole loop through the CLI -----------------------------------------------------------
def _weights_scenario(tmp_path):
    scenario = tmp_path / "cell.toml"
    scenario.write_text(
        '[robot]\nsource = "kuka_kr270_r2700"\n[calibration]\nmodel = "combined"\n'
        'sigma = 3e-5\nexperiments = 24\nforce_max = 1000.0\nloads = "weights"\n'
        f"masses = {list(MASSES)}\nload_com = {list(COM)}\n"
        "[[test_poses]]\nq = [0.2, -1.0, 0.5, 0.1, 0.6, 0.0]\n")
    return scenario


def test_sheet_filled_with_simulated_measurements_identifies(tmp_path, capsys):
    """robocal sheet -> the tracker's readings in the sheet's cells -> robocal identify; a
    mass changed on one line makes identify exit 2 with the line."""
    robot = robocal.load_robot("kuka_kr270_r2700")
    masses = [MASSES[k % 3] if k % 4 else 0.0 for k in range(24)]
    plan = _write_plan(tmp_path, _plan_data(robot, masses, seed=5))
    sheet = tmp_path / "sheet.csv"
    assert main(["sheet", str(plan), "-o", str(sheet)]) == 0
    weights = HungWeights(MASSES, COM, tuple(robot.tool_points[0]))
    model = build_model(robot, "combined", force=1000.0, loads=weights)
    truth = perturbed_values(model, np.random.default_rng(0))
    data = json.loads(plan.read_text())["experiments"]
    q, w = np.array([e["q"] for e in data]), np.array([e["wrench"] for e in data])
    sim = simulate_measurements(model.apply(truth), q, w, SIGMA, np.random.default_rng(1), TRACKER)
    text = sheet.read_text().splitlines()
    n_head = next(k for k, ln in enumerate(text) if not ln.startswith("#"))
    filled = text[:n_head + 1] + [ln[:-2] + ",".join(repr(float(x)) for x in p)
                                  for ln, p in zip(text[n_head + 1:], sim.position_tracker)]
    sheet.write_text("\n".join(filled) + "\n")
    assert read_measurements(sheet, robot).mass.tolist() == masses
    scenario = _weights_scenario(tmp_path)
    out = tmp_path / "calibrated"
    assert main(["identify", str(scenario), str(sheet), "-o", str(out),
                 "--no-cross-validation"]) == 0
    assert "calibrated robot written to" in capsys.readouterr().out
    filled[n_head + 2] = filled[n_head + 2].replace(",100.0,0,", ",50.0,0,")
    sheet.write_text("\n".join(filled) + "\n")
    assert main(["identify", str(scenario), str(sheet), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{sheet}, line {n_head + 3}: mass 50 kg, but the force" in err
    assert "Traceback" not in err


def test_write_measurements_writes_the_mass_only_with_hung_weights(tmp_path, kr270):
    lines = _filled_lines(kr270, [100.0, 0.0])
    assert lines[1].split(",")[8:16] == ["fx", "fy", "fz", "mx", "my", "mz", "mass", "target"]
    q, w = _weights_experiments(kr270, [0.0, 0.0])
    model = build_model(kr270, "geometric")
    table = simulate_measurements(model.apply(np.zeros(len(model.parameter_names))), q, w, SIGMA,
                                  np.random.default_rng(1))
    path = write_measurements(table, tmp_path / "m.csv", kr270.joint_kinds)
    assert "mass" not in path.read_text()
    with pytest.raises(MeasurementFileError, match=r"experiment id\(s\) \['2'\] are not among the "
                                                   r"plan's 1 experiments"):
        with_masses(table, [0.0])


def test_export_refuses_loads_without_masses(tmp_path, kr270, capsys):
    data = _plan_data(kr270, SEQUENCE)
    for e in data["experiments"]:
        del e["mass"]
    plan = _write_plan(tmp_path, data)
    assert main(["export", str(plan), "--format", "krl", "-o", str(tmp_path / "p.src")]) == 2
    err = capsys.readouterr().err
    assert "hung weights need both the top-level loads (kind, masses, load_com) and a mass per " \
           "experiment; the file has only loads" in err and "Traceback" not in err


def test_simulate_measurements_script_writes_the_plans_masses(tmp_path, kr270, capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "scripts" / "simulate_measurements.py"
    spec = importlib.util.spec_from_file_location("simulate_measurements_script", path)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    plan = _write_plan(tmp_path, _plan_data(kr270, SEQUENCE))
    out = tmp_path / "m.csv"
    assert script.main([str(_weights_scenario(tmp_path)), str(plan), "-o", str(out),
                        "--repeats", "2"]) == 0
    table = read_measurements(out, kr270)
    np.testing.assert_array_equal(table.mass, [m for m in SEQUENCE for _ in range(2)])
    np.testing.assert_allclose(table.wrench_world[:, 2], -table.mass * G, rtol=1e-15)
