"""Nothing escapes the output folder and nothing of the user's is deleted (docs/limits.md).

Ids from a scenario become file names only when they are names; ``abte run --out`` replaces only a folder
that is empty or that abte wrote, and refuses others before any work; files get the umask's mode; an
interrupted, killed or failed run leaves nothing that the next run does not clean. The full-disk and
read-only cases mount a small tmpfs, which needs root: elsewhere they skip and say so.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from abte_dsl import atomic
from abte_dsl.cli import main
from abte_dsl.errors import AbteError

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def project(tmp_path) -> Path:
    """A copy of the project's trees, grammars and scenarios."""
    for folder in ("trees", "grammars", "scenarios"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    return tmp_path


def abte(*args: str):
    result = CliRunner().invoke(main, list(args))
    if result.exception and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".partial-" in p.name or ".old-" in p.name
                  or p.name.endswith(".tmp"))


# ---------------------------------------------------------------------------------------------- finding 1

@pytest.mark.parametrize("rid, message", [
    ("../../scenarios/victim", "contains forbidden character(s) . /"),
    ("a/b", "contains forbidden character(s) /"),
    ("R1&#10;x", "contains the control character '\\n'"),
    ("R1&#9;", "contains the control character '\\t'"),
])
def test_a_robot_id_that_is_no_name_is_refused(project, rid, message):
    victim = project / "scenarios" / "victim.xml"
    victim.write_text("mine")
    text = (project / "scenarios" / "tiny.xml").read_text().replace('id="R1-1"', f'id="{rid}"')
    (project / "scenarios" / "s.xml").write_text(text)
    for command in (["check"], ["run", "--out", str(project / "out")]):
        result = abte(*command, str(project / "scenarios" / "s.xml"))
        assert result.exit_code == 2 and message in result.stderr, result.stderr
        assert "robot id" in result.stderr and ":23:" in result.stderr  # the line of the robot's id
    assert victim.read_text() == "mine" and not (project / "out").exists()


@pytest.mark.parametrize("name", ["../x", "a/b", "..", ".", "", "a\\b", "x\0"])
def test_output_paths_stay_inside_their_folder(tmp_path, name):
    with pytest.raises(AbteError, match="cannot be used as a file name"):
        atomic.child(tmp_path, name, ".xml")
    assert atomic.child(tmp_path, "R1-1", ".xml") == tmp_path / "R1-1.xml"


# ---------------------------------------------------------------------------------------------- finding 2

def test_out_never_replaces_the_folder_of_its_inputs(project):
    (project / "s2").mkdir()
    text = (project / "scenarios" / "tiny.xml").read_text()
    (project / "s2" / "tiny.xml").write_text(text)
    result = abte("run", str(project / "s2" / "tiny.xml"), "--out", str(project / "s2"))
    assert result.exit_code == 2 and "the output folder holds the input" in result.stderr
    assert (project / "s2" / "tiny.xml").read_text() == text
    result = abte("run", str(project / "scenarios" / "tiny.xml"), "--out", str(project))
    assert result.exit_code == 2 and "holds the input" in result.stderr


def test_out_refuses_a_folder_abte_did_not_write(project):
    (project / "mine").mkdir()
    (project / "mine" / "notes.txt").write_text("keep me")
    result = abte("run", str(project / "scenarios" / "tiny.xml"), "--out", str(project / "mine"))
    assert result.exit_code == 2 and "holds files abte did not write" in result.stderr
    assert "choose a new or empty folder" in result.stderr and "evolving" not in result.stderr  # before any work
    assert (project / "mine" / "notes.txt").read_text() == "keep me" and leftovers(project) == []


def test_out_refuses_the_current_folder_and_files_before_any_work(project, monkeypatch):
    monkeypatch.chdir(project / "scenarios")
    result = abte("run", "tiny.xml", "--out", ".")
    assert result.exit_code == 2 and "may not be the current folder" in result.stderr
    result = abte("run", "tiny.xml", "--out", "..")
    assert result.exit_code == 2 and "may not be the current folder or one above it" in result.stderr
    Path("afile").write_text("x")
    result = abte("run", "tiny.xml", "--out", "afile/sub")
    assert result.exit_code == 2 and "afile is a file, not a folder" in result.stderr
    assert "Traceback" not in result.stderr and Path("afile").read_text() == "x"


def test_out_replaces_its_own_output_and_an_empty_folder(project):
    out = project / "out"
    out.mkdir()
    scenario = str(project / "scenarios" / "tiny.xml")
    assert abte("run", scenario, "--out", str(out), "--no-images").exit_code == 0
    assert (out / atomic.MARKER).is_file() and (out / "metrics.json").is_file()
    (out / "stale.txt").write_text("from an earlier run")  # inside abte's own folder: replaced with it
    assert abte("run", scenario, "--out", str(out), "--no-images").exit_code == 0
    assert not (out / "stale.txt").exists() and leftovers(project) == []


@pytest.fixture
def tmpfs(tmp_path):
    """A 40 KiB tmpfs (root only), unmounted afterwards."""
    mount = tmp_path / "mnt"
    mount.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a small tmpfs needs root and mount(8)")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=40k", "tmpfs", str(mount)], capture_output=True)
    if done.returncode:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=True)


def test_a_full_disk_is_a_clear_error_and_keeps_the_previous_output(project, tmpfs):
    (tmpfs / "out").mkdir()
    (tmpfs / "out" / atomic.MARKER).write_text(atomic.MARKER_TEXT)
    (tmpfs / "out" / "metrics.json").write_text("previous")
    result = abte("run", str(project / "scenarios" / "tiny.xml"), "--out", str(tmpfs / "out"), "--no-images")
    assert result.exit_code == 2, result.stderr
    assert "cannot write: No space left on device" in result.stderr and "Traceback" not in result.stderr
    assert (tmpfs / "out" / "metrics.json").read_text() == "previous" and leftovers(tmpfs) == []


def test_a_read_only_file_system_is_refused_before_any_work(project, tmpfs):
    subprocess.run(["mount", "-o", "remount,ro", str(tmpfs)], check=True)
    result = abte("run", str(project / "scenarios" / "tiny.xml"), "--out", str(tmpfs / "out"))
    assert result.exit_code == 2 and "read-only file system" in result.stderr, result.stderr
    assert "evolving" not in result.stderr


# ---------------------------------------------------------------------------------------------- finding 3

def test_files_get_the_umask_mode(project):
    tree = project / "trees" / "command.xml"
    tree.chmod(0o644)
    previous = os.umask(0o022)
    try:
        assert abte("fmt", str(tree), "-o", str(tree)).exit_code == 0
        assert tree.stat().st_mode & 0o777 == 0o644
        os.umask(0o027)
        atomic.write_text(project / "new.txt", "x")
        assert (project / "new.txt").stat().st_mode & 0o777 == 0o640
        os.umask(0o022)
        out = project / "out"
        assert abte("run", str(project / "scenarios" / "tiny.xml"), "--out", str(out)).exit_code == 0
    finally:
        os.umask(previous)
    modes = {p.relative_to(out).as_posix(): p.stat().st_mode & 0o777 for p in out.rglob("*") if p.is_file()}
    assert set(modes.values()) == {0o644}, modes
    assert any(name.endswith((".svg", ".dot")) for name in modes)  # the drawings too


def test_a_replaced_file_keeps_its_mode(project):
    """``abte fmt g.xml -o g.xml`` of a private (0600) or group-writable (0664) file keeps it so."""
    tree = project / "trees" / "command.xml"
    for mode in (0o600, 0o664, 0o755):
        tree.chmod(mode)
        assert abte("fmt", str(tree), "-o", str(tree)).exit_code == 0
        assert tree.stat().st_mode & 0o777 == mode


def test_bound_never_replaces_an_allocation_json_it_was_not_told_to(project, monkeypatch):
    pytest.importorskip("ortools")
    monkeypatch.chdir(project)
    (project / "allocation.json").write_text("mine")
    result = CliRunner().invoke(main, ["bound", "scenarios/tiny.xml", "--time-limit", "5"])
    assert result.exit_code == 2
    assert result.stderr == ("allocation.json: allocation.json exists (pass -o allocation.json to replace it, "
                             "or -o FILE to write elsewhere)\n")
    assert (project / "allocation.json").read_text() == "mine"
    assert abte("bound", "scenarios/tiny.xml", "--time-limit", "5", "-o", "allocation.json").exit_code == 0
    assert (project / "allocation.json").read_text().startswith("{")


# ---------------------------------------------------------------------------------------------- finding 4

def dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_what_a_killed_run_leaves_is_cleaned_next_time(project):
    pid = dead_pid()
    out = project / "out"
    for name in (f".out.partial-{pid}", f".out.old-{pid}"):
        (project / name / "robots").mkdir(parents=True)
        (project / name / atomic.MARKER).write_text(atomic.MARKER_TEXT)
    (project / "notmine.partial-1").mkdir()  # not ours by name: left alone
    (project / f".out.partial-{pid}-user").mkdir()
    (project / f".x.xml.{pid}-abcd.tmp").write_text("half")
    assert abte("run", str(project / "scenarios" / "tiny.xml"), "--out", str(out), "--no-images").exit_code == 0
    atomic.write_text(project / "x.xml", "whole")
    assert leftovers(project) == [f".out.partial-{pid}-user", "notmine.partial-1"]


def test_a_run_killed_during_the_swap_gets_its_previous_output_back(project):
    pid = dead_pid()
    old = project / f".out.old-{pid}"
    old.mkdir()
    (old / atomic.MARKER).write_text(atomic.MARKER_TEXT)
    (old / "metrics.json").write_text("previous")
    atomic.check_folder(project / "out")
    assert (project / "out" / "metrics.json").read_text() == "previous" and not old.exists()


@pytest.mark.parametrize("signum, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signalled_run_leaves_nothing_behind(project, signum, status):
    # disaster_rescue.xml with 40 robots evolved in one process, some 6 s of work, so that the signal lands
    # in the pipeline's work however late a loaded machine sends it (tiny.xml's whole run would end before)
    proc = subprocess.Popen([sys.executable, "-m", "abte_dsl", "run", "scenarios/disaster_rescue.xml", "--groups", "10",
                             "--workers", "1", "--out", "out"],
                            cwd=project, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    staging = project / f".out.partial-{proc.pid}"
    deadline = time.monotonic() + 60
    while not staging.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert staging.exists(), proc.communicate()
    time.sleep(0.3)  # into the pipeline's work
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status, err
    assert "interrupted: nothing was written to out" in err and "Traceback" not in err
    assert not (project / "out").exists() and leftovers(project) == []


def test_a_second_run_on_a_folder_in_use_is_refused_and_the_first_is_kept(project):
    """Two real ``abte run`` on one --out: the second is refused at once (the lock beside the folder), the
    first finishes and its output is whole; neither shows a traceback, and the lock is gone after."""
    run = [sys.executable, "-m", "abte_dsl", "run", "--out", "out", "--no-images", "--no-btlog"]
    first = subprocess.Popen([*run, "scenarios/disaster_rescue.xml"], cwd=project, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (project / f".out.partial-{first.pid}").exists() and first.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    second = subprocess.run([*run, "scenarios/tiny.xml"], cwd=project, capture_output=True, text=True, timeout=60)
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    assert second.returncode == 2, second.stderr
    assert (f"out: another run (process {first.pid}) is writing this output folder (wait for it to finish, "
            "or choose another --out)") in second.stderr
    assert "Traceback" not in second.stderr + err
    assert (project / "out" / "report.html").is_file()
    assert leftovers(project) == [] and not (project / ".out.lock").exists()


def test_runs_started_together_on_one_folder_each_finish_or_are_refused(project):
    """Four runs at once, again and again: each ends with its output swapped in or with the clear refusal,
    never an OSError of two swaps crossing."""
    run = [sys.executable, "-m", "abte_dsl", "run", "scenarios/tiny.xml", "--out", "out", "--no-images",
           "--no-btlog", "--method", "greedy"]
    for _ in range(2):
        procs = [subprocess.Popen(run, cwd=project, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for _ in range(4)]
        ends = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
        for status, err in ends:
            assert status == 0 or (status == 2 and "is writing this output folder" in err), err
            assert "Traceback" not in err
        assert any(status == 0 for status, _ in ends)
        assert (project / "out" / "metrics.json").is_file() and leftovers(project) == []
        assert not (project / ".out.lock").exists()


def snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    """Every file below ``folder``: its bytes and its modification time."""
    return {str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


HELD_DOT = """#!/bin/sh
# graphviz's dot with its input held back: says it started, and the real dot waits {hold} s for the DOT source
{{ : > "{ready}/$$"; sleep {hold}; cat; }} | "{dot}" "$@"
"""


@pytest.mark.requires("dot")
@pytest.mark.parametrize("group, hold", [(True, 30), (False, 1)], ids=["ctrl-c-to-the-group", "sigint-to-abte"])
def test_an_interrupt_while_dot_runs_keeps_the_previous_output_and_leaves_nothing(project, tmp_path_factory,
                                                                                  group, hold):
    # Ctrl-C at a terminal sends SIGINT to the whole process group, abte and its dot processes alike;
    # `kill -INT` to abte alone leaves the running dot to finish its drawing, which abte must then drop.
    # To land the signal while dot runs, every time, the `dot` first on PATH is the real one fed only after
    # `hold` seconds, through a script that marks in `ready` when it starts; the test signals at the mark.
    previous = project / "out" / "robots"  # what an earlier run wrote: abte's marker, a drawing, metrics
    previous.mkdir(parents=True)
    (project / "out" / atomic.MARKER).write_text(atomic.MARKER_TEXT)
    (project / "out" / "metrics.json").write_text("{}\n")
    (previous / "R1-1.svg").write_text("<svg/>\n")
    before, inputs = snapshot(project / "out"), snapshot(project / "scenarios") | snapshot(project / "trees")
    ready, held = tmp_path_factory.mktemp("ready"), tmp_path_factory.mktemp("bin")
    (held / "dot").write_text(HELD_DOT.format(ready=ready, dot=shutil.which("dot"), hold=hold))
    (held / "dot").chmod(0o755)
    proc = subprocess.Popen([sys.executable, "-m", "abte_dsl", "run", "scenarios/tiny.xml", "--out", "out"],
                            cwd=project, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PATH": f"{held}{os.pathsep}{os.environ['PATH']}"},
                            start_new_session=True)  # its own group, as a shell gives a command
    deadline = time.monotonic() + 60
    while not any(ready.iterdir()) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert any(ready.iterdir()), proc.communicate()
    time.sleep(0.2)  # the real dot is up, waiting for its input
    if group:
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted: nothing was written to out" in err and "Traceback" not in err
    assert snapshot(project / "out") == before  # the previous run's output, as it was: no drawing, no stray file
    assert snapshot(project / "scenarios") | snapshot(project / "trees") == inputs
    assert leftovers(project) == [] and sorted(p.name for p in project.iterdir()) == ["grammars", "out",
                                                                                       "scenarios", "trees"]


def test_an_interrupt_while_drawing_writes_no_drawing_afterwards(tmp_path, monkeypatch, palette):
    from abte_dsl import report
    from abte_dsl.bt.tree import Node
    from abte_dsl.bt.xml import document

    slow = []

    def draw(source, outputs):
        if outputs[0][0].stem == "A":
            raise KeyboardInterrupt
        time.sleep(0.2)
        slow.append(outputs)
        for path in outputs[0]:
            path.write_text("drawing")

    monkeypatch.setattr(report, "draw", draw)
    docs = {rid: document(Node("AlwaysSuccess", {"name": rid})) for rid in ("A", *(f"R{k}" for k in range(6)))}
    with pytest.raises(KeyboardInterrupt):
        report.draw_all(docs, tmp_path, palette)
    written = sorted(p.name for p in tmp_path.iterdir())
    time.sleep(0.5)
    assert sorted(p.name for p in tmp_path.iterdir()) == written  # nothing lands after draw_all returned
