"""Batch files: key paths, the expansion of [set], [grid] and [random] into jobs, and the
one-line errors of bad batch files."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_runner import assert_one_error_line, ropekit
from scene_texts import cantilever_toml

from ropekit.batch import BatchError, load_batch
from ropekit.batch.index import index_csv
from ropekit.batch.keys import assign, locate, parse_key


@pytest.mark.parametrize("text, path", [
    ("rods.rope.elements", ("rods", "rope", "elements")),
    ("constraints[0].at", ("constraints", 0, "at")),
    ("energy.kinetic[-1]", ("energy", "kinetic", -1)),
    ('rods."my rope.1".elements', ("rods", "my rope.1", "elements")),
    ("loads[0].force[2]", ("loads", 0, "force", 2)),
])
def test_key_paths_parse(text, path):
    assert parse_key(text) == path


@pytest.mark.parametrize("text", ["", "rods.", ".rods", "rods..rope", "[0]", "rods rope", "rods.[0]", 'rods."x'])
def test_bad_key_paths_are_refused(text):
    with pytest.raises(ValueError):
        parse_key(text)


def test_locate_and_assign():
    doc = {"rods": {"rope": {"elements": 4}}, "loads": [{"force": [0, 0, -1]}]}
    assert locate(doc, parse_key("loads[0].force[2]")) == -1
    assign(doc, parse_key("rods.rope.damping"), 0.1)  # a new key of an existing table
    assert doc["rods"]["rope"]["damping"] == 0.1
    with pytest.raises(KeyError, match="did you mean 'rope'"):
        assign(doc, parse_key("rods.rop.elements"), 8)
    with pytest.raises(KeyError, match="has 1 entries"):
        locate(doc, parse_key("loads[3]"))


def write(tmp_path: Path, batch: str) -> Path:
    (tmp_path / "beam.toml").write_text(cantilever_toml("beam"))
    path = tmp_path / "batch.toml"
    path.write_text('[batch]\nscene = "beam.toml"\n' + batch)
    return path


def test_grid_is_the_product_in_order_with_set_applied(tmp_path):
    batch = load_batch(write(tmp_path, """
[set]
"analysis.load_steps" = 3
[grid]
"rods.beam.elements" = [4, 8, 16]
"loads[0].force" = [[0, 0, -1], [0, 0, -2]]
"""))
    assert batch.name == "batch" and [j.id for j in batch.jobs] == [f"job_{i:04d}" for i in range(6)]
    assert [tuple(j.params.values()) for j in batch.jobs] == [
        (4, [0, 0, -1]), (4, [0, 0, -2]), (8, [0, 0, -1]), (8, [0, 0, -2]), (16, [0, 0, -1]), (16, [0, 0, -2])]
    for job in batch.jobs:
        assert job.document["analysis"]["load_steps"] == 3
        assert job.document["rods"]["beam"]["elements"] == job.params["rods.beam.elements"]
        assert job.document["loads"][0]["force"] == job.params["loads[0].force"]
    assert len({job.digest for job in batch.jobs}) == 6


RANDOM = """
[random]
count = {count}
seed = {seed}
"rods.beam.section.diameter" = {{ log_uniform = [0.005, 0.02] }}
"analysis.load_steps" = {{ integers = [2, 5] }}
{extra}
"""


def draws(tmp_path: Path, count: int = 5, seed: int = 3, extra: str = "") -> list[dict]:
    return [dict(j.params) for j in load_batch(write(tmp_path, RANDOM.format(count=count, seed=seed,
                                                                             extra=extra))).jobs]


def test_random_draws_are_seeded_in_range_and_stable(tmp_path):
    first = draws(tmp_path)
    assert first == draws(tmp_path)  # the same file gives the same jobs
    assert draws(tmp_path, seed=4) != first
    for params in first:
        assert 0.005 <= params["rods.beam.section.diameter"] <= 0.02
        assert params["analysis.load_steps"] in (2, 3, 4, 5)
    # more draws and another key leave the earlier jobs' values as they were
    more = draws(tmp_path, count=8, extra='"rods.beam.elements" = { choice = [4, 8] }')
    for old, new in zip(first, more):
        assert {k: new[k] for k in old} == old


@pytest.mark.parametrize("batch, key, fragment", [
    ('[grid]\n"rods.bean.elements" = [4]\n', 'grid."rods.bean.elements"', "did you mean 'beam'"),
    ('[grid]\n"rods.beam.elements" = []\n', 'grid."rods.beam.elements"', "non-empty list"),
    ('[grid]\n"rods..beam" = [1]\n', 'grid."rods..beam"', "not a key path"),
    ('[random]\n"rods.beam.elements" = { gaussian = [1, 2] }\n', 'random."rods.beam.elements".gaussian',
     "unknown distribution"),
    ('[random]\n"analysis.load_steps" = { uniform = [5, 1] }\n', 'random."analysis.load_steps".uniform', "[low, high]"),
    ('[random]\ncount = 0\n"analysis.load_steps" = { uniform = [1, 5] }\n', "random.count", "at least 1"),
    ('[grids]\n', "grids", "did you mean 'grid'"),
])
def test_bad_batch_files_name_the_key(tmp_path, batch, key, fragment):
    path = write(tmp_path, batch)
    with pytest.raises(BatchError) as info:
        load_batch(path)
    assert info.value.file == str(path) and info.value.key == key and fragment in info.value.reason


def test_base_scene_must_load(tmp_path):
    (tmp_path / "broken.toml").write_text(cantilever_toml("broken").replace("elements = 4", "elements = -1"))
    path = tmp_path / "batch.toml"
    path.write_text('[batch]\nscene = "broken.toml"\n')
    proc = ropekit("batch", "batch.toml", cwd=tmp_path)
    assert proc.returncode == 2
    assert_one_error_line(proc, "batch.toml: batch.scene: the base scene does not load", "rods.beam.elements")
    assert not (tmp_path / "out").exists()


def test_cli_lists_jobs_without_running(tmp_path):
    write(tmp_path, '[grid]\n"rods.beam.elements" = [4, 8]\n')
    proc = ropekit("batch", "batch.toml", "--list", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == ["job_0000  rods.beam.elements = 4", "job_0001  rods.beam.elements = 8"]
    assert not (tmp_path / "out").exists()


def test_index_csv_splits_vectors_into_columns():
    rows = [{"id": "job_0000", "status": "completed", "message": "", "wall_seconds": 0.5, "folder": "jobs/job_0000",
             "params": {"loads[0].force": [0, 0, -1.5]}, "results": {"probes[0].position": [1.0, 0.0, None]}},
            {"id": "job_0001", "status": "failed", "message": "bad, \"quoted\"", "wall_seconds": None,
             "folder": "jobs/job_0001", "params": {"loads[0].force": [0, 0, -3]}, "results": {}}]
    lines = index_csv(rows).splitlines()
    assert lines[0] == ("id,status,message,wall_seconds,folder,loads[0].force[0],loads[0].force[1],"
                        "loads[0].force[2],probes[0].position[0],probes[0].position[1],probes[0].position[2]")
    assert lines[1] == "job_0000,completed,,0.5,jobs/job_0000,0,0,-1.5,1.0,0.0,"
    assert lines[2] == 'job_0001,failed,"bad, ""quoted""",,jobs/job_0001,0,0,-3,,,'
