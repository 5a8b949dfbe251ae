"""``robocal compare`` on a scenario with a target accuracy: the fewest experiments each criterion
needs, checked against a brute scan of plans at m - 1 and m."""

import dataclasses
import re
from pathlib import Path

import pytest

import robocal
from robocal.planning.planner import plan_experiments

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "scripts" / "examples" / "paper_2r_five.toml"
TARGET = 6e-5


@pytest.fixture
def target_scenario(tmp_path):
    text = EXAMPLE.read_text()
    assert re.search(r"(?m)^experiments = 5$", text)
    path = tmp_path / "target.toml"
    path.write_text(re.sub(r"(?m)^experiments = 5$", f"target_rms_error = {TARGET}", text))
    return path


def _rows(out: str) -> dict:
    rows = {}
    for line in out.splitlines():
        parts = line.split()
        if parts and parts[0] in ("D", "test-pose", "E"):
            rows[parts[0]] = parts[1:]
    return rows


def test_compare_gives_the_fewest_experiments_each_criterion_needs(target_scenario, cli):
    status, out, _ = cli(["compare", target_scenario, "--criteria", "D", "test-pose", "-q"],
                         [target_scenario])
    assert status == 0
    assert "target max RMS error 0.0600 mm" in out
    rows = _rows(out)
    sc = robocal.load_scenario(target_scenario)
    for name in ("D", "test-pose"):
        m = int(rows[name][0])
        errors = []
        for k in (m - 1, m):
            options = dataclasses.replace(sc.options, criterion=name, experiments=k)
            errors.append(plan_experiments(sc.problem, options).evaluation.max_rms_error)
        assert errors[0] > TARGET >= errors[1], (name, m, errors)
        assert float(rows[name][1]) == pytest.approx(errors[1] * 1e3, abs=6e-5)
    # the paper's claim in this form: test-pose reaches the target with fewer experiments than D
    assert int(rows["test-pose"][0]) < int(rows["D"][0])


def test_compare_option_overrides_and_an_unreachable_target_is_stated(cli):
    status, out, _ = cli(["compare", EXAMPLE, "--criteria", "test-pose", "-q",
                          "--target-error", "1e-9"], [EXAMPLE])
    assert status == 0 and "not reached" in out and "certified bound" in out
    status, _, err = cli(["compare", EXAMPLE, "--target-error", "-3"])
    assert status == 2 and "--target-error takes metres" in err
