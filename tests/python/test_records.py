"""The run record (pi2kcca.records, issue 24 item 3): a typed value with its format name and
version, written and read back without loss, checked on reading with errors that name the
field, and the previous release's records (format 1, the four algorithms' and the baselines')
still read (tests/python/data/: files written by release 0.1.0's `pi2kcca run` and
`reproduce --baselines`, before this format existed)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from pi2kcca.plan import RunSpec
from pi2kcca.records import (
    RUN_FORMAT,
    RUN_FORMAT_VERSION,
    RunRecord,
    Success,
    read_run_record,
)
from pi2kcca.runs import run
from pi2kcca.task_files import resolve_task

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def record() -> RunRecord:
    spec = RunSpec(resolve_task("scara-one-via"), "pi2_cma", 0, 3, 4, (), (0, 2))
    return run(spec)


def test_a_record_survives_json_unchanged(record, tmp_path):
    data = record.to_json()
    assert data["format"] == RUN_FORMAT and data["format_version"] == RUN_FORMAT_VERSION == 2
    assert data["evaluator"] == "model"
    # Through a file, as runs/ and run.json hold it.
    path = tmp_path / "r.json"
    path.write_text(json.dumps(data))
    back = read_run_record(path)
    assert back == record
    assert back.to_json() == data
    assert isinstance(back.success, Success)
    # Optional fields appear only when set.
    assert "stopped_at_success" not in data and "command" not in data


def test_the_record_is_consistent_with_itself(record):
    assert record.updates == 4 == len(record.history["best_cost"])
    assert record.learning_curve[0] == record.initial_cost
    assert record.learning_curve[-1] == record.final_cost
    assert record.decline_rate == pytest.approx(
        (record.initial_cost - record.final_cost) / record.initial_cost, rel=1e-15)
    assert len(record.success.end_error_curve_mm) == 5
    assert sorted(record.snapshots) == ["0", "2"]
    assert record.settings()["seed"] == 3


@pytest.mark.parametrize("change, message", [
    (lambda d: d.pop("final_cost"), r"run: missing 'final_cost'"),
    (lambda d: d.update(repeat="0"), r"run.repeat: expected <class 'int'>, got str"),
    (lambda d: d.update(learning_curve=d["learning_curve"][:-1]),
     r"run.learning_curve: 4 values, expected the updates made \+ 1 = 5"),
    (lambda d: d.update(final_cost=1.0), "final_cost is not the last learning_curve value"),
    (lambda d: d["history"].update(best_cost=[1.0]), r"run.history.best_cost: expected one value "
                                                     r"per update \(4\)"),
    (lambda d: d.update(evaluator="gazebo"), "run.evaluator: expected one of model, robot, "
                                             "mujoco, external, got 'gazebo'"),
    (lambda d: d.update(start="ik"), "run.start: expected 'model', 'kinematic' or none, got "
                                     "'ik'"),
    (lambda d: d.update(format_version=3), "format 'pi2kcca.run' version 3 is not a run record"),
    (lambda d: d.update(format="pi2kcca.results"), "format 'pi2kcca.results' version 2"),
    (lambda d: d["success"].pop("at_end"), r"run.success: missing 'at_end'"),
    (lambda d: d["options"].pop("algorithm"), r"run.options: missing 'algorithm'"),
])
def test_a_damaged_record_is_refused_naming_what_is_wrong(record, change, message):
    data = copy.deepcopy(record.to_json())
    change(data)
    with pytest.raises(ValueError, match=message):
        RunRecord.from_json(data)


def test_an_interrupted_record_holds_the_updates_it_made(record):
    spec = RunSpec(resolve_task("scara-one-via"), "pi2", 0, 1, 10, (), ())
    calls = []
    stopped = run(spec, should_stop=lambda: calls.append(1) or len(calls) >= 3)
    assert stopped.interrupted_after_iteration == 3 and stopped.updates == 3
    assert RunRecord.from_json(stopped.to_json()) == stopped


@pytest.mark.parametrize("name", ["v1-run.json", "v1-baseline-run.json"])
def test_the_previous_release_records_still_read(name):
    data = json.loads((DATA / name).read_text())
    assert data["format_version"] == 1
    record = RunRecord.from_json(data)
    assert record.evaluator == "model"  # release 0.1.0 measured every run on the model
    assert record.final_cost == data["final_cost"]
    assert record.success.rollouts_to_success == data["success"]["rollouts_to_success"]
    assert record.learning_curve == data["learning_curve"]
    # Written again it is this release's format with the same content.
    again = record.to_json()
    assert again["format"] == RUN_FORMAT and again["format_version"] == 2
    assert {k: v for k, v in again.items() if k not in ("format", "format_version",
                                                        "evaluator")} == {
        k: v for k, v in data.items() if k not in ("format", "format_version")}


def test_a_file_that_is_not_a_record_reads_as_none(tmp_path):
    for text in ("", "{", "[]", json.dumps({"format": "pi2kcca.plan"})):
        path = tmp_path / "x.json"
        path.write_text(text)
        assert read_run_record(path) is None
    assert read_run_record(tmp_path / "missing.json") is None


def test_a_folder_of_the_previous_release_resumes_and_reports(tmp_path, capsys):
    # tests/python/data/v1-reproduce: `pi2kcca reproduce --tasks scara-one-via --algorithms pi2
    # --repeats 2 --iterations 3` of release 0.1.0 (its plan.json, results.json and runs/).
    # --resume reuses both stored runs (none is redone) and rewrites the report from them.
    import shutil

    from pi2kcca import cli

    folder = tmp_path / "old"
    shutil.copytree(DATA / "v1-reproduce", folder)
    stored = {p.name: p.read_text() for p in (folder / "runs").rglob("*.json")}
    assert cli.main(["reproduce", "--tasks", "scara-one-via", "--algorithms", "pi2", "--repeats",
                     "2", "--iterations", "3", "--workers", "1", "--resume", "--paper-update",
                     "-o", str(folder)]) == 0
    assert "2 already done" in capsys.readouterr().err
    assert {p.name: p.read_text() for p in (folder / "runs").rglob("*.json")} == stored
    results = json.loads((folder / "results.json").read_text())
    old = json.loads((DATA / "v1-reproduce" / "results.json").read_text())
    assert results["summary"]["scara-one-via"]["algorithms"]["pi2"]["median"] == \
        old["summary"]["scara-one-via"]["algorithms"]["pi2"]["median"]
    assert (folder / "report.md").is_file()
    assert cli.main(["report", str(folder)]) == 0
