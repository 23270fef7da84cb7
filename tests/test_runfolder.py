import json

import pytest

from lmpdem.errors import RunFolderError
from lmpdem.runfolder import COMPLETE, RunFolder, write_json_atomic


def test_lifecycle(tmp_path):
    rf = RunFolder.create(tmp_path / "r", command=["x"])
    assert rf.manifest["status"] == "incomplete"
    with pytest.raises(RunFolderError, match="not complete"):
        rf.result()
    rf.write_inputs({"in.lmp": "units si\n", "sub/a.mol": "x"})
    assert (rf.path / "sub" / "a.mol").read_text() == "x"
    rf.write_result({"values": {"a": 1}})
    again = RunFolder.open(rf.path)
    assert again.manifest["status"] == COMPLETE and again.result()["values"]["a"] == 1
    assert "ended" in again.manifest and again.manifest["versions"]["lmpdem"]


def test_never_overwrites_unless_asked(tmp_path):
    RunFolder.create(tmp_path / "r")
    with pytest.raises(RunFolderError, match="already holds a run.*--overwrite"):
        RunFolder.create(tmp_path / "r")
    assert RunFolder.create(tmp_path / "r", overwrite=True).manifest["status"] == "incomplete"


def test_inputs_cannot_escape(tmp_path):
    rf = RunFolder.create(tmp_path / "r")
    with pytest.raises(RunFolderError, match="outside"):
        rf.write_inputs({"../evil": "x"})


def test_atomic_write_leaves_old_file_on_failure(tmp_path, monkeypatch):
    import os

    f = tmp_path / "m.json"
    write_json_atomic(f, {"a": 1})

    def killed(*a):
        raise KeyboardInterrupt  # a kill between writing the temporary file and the rename

    monkeypatch.setattr(os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        write_json_atomic(f, {"a": 2})
    monkeypatch.undo()
    assert json.loads(f.read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]
