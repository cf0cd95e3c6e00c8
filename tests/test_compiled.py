"""The compiled core (abte_dsl/compiled.py): built where a C compiler is, and the same results as the
plain source, a seeded robot's evolution and its world alike."""

from __future__ import annotations

import importlib.machinery
import json
import os
import shutil
import subprocess
import sys
import sysconfig

import pytest

from abte_dsl import compiled

# One robot's GE on the paper's world, fitness and all (every module of compiled.MODULES runs), shortened.
RUN = """
import hashlib, json, sys
from abte_dsl import compiled
if sys.argv[1] == "plain":
    compiled.plain()
from dataclasses import asdict, replace
from abte_dsl.cli.project import load_project
from abte_dsl.command.layer import auction_scenario
from abte_dsl.ge.grammar import read_grammar
from abte_dsl.pipeline import evolve_robot, with_seed
loaded, project = load_project("scenarios/disaster_rescue.xml", None, ())
loaded = with_seed(replace(loaded, evolution=replace(loaded.evolution, generations=8)), 3)
plan = auction_scenario(loaded, project.command, project.palette).allocation.plan()
evolved = evolve_robot(loaded, read_grammar(loaded.grammar), "R2-3", plan["R2-3"])
history = [{k: v for k, v in asdict(s).items() if k != "seconds"} for s in evolved.history]
print(json.dumps({"compiled": compiled.compiled(), "phenotype": evolved.phenotype,
                  "history": hashlib.sha256(json.dumps(history).encode()).hexdigest()}))
"""


def run(mode: str, root) -> dict:
    done = subprocess.run([sys.executable, "-c", RUN, mode], cwd=root, capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def test_plain_and_compiled_give_the_same_run(root):
    plain, built = run("plain", root), run("compiled", root)
    assert plain["compiled"] == []
    assert built["compiled"] == [m for m in compiled.MODULES if compiled.built(m)]
    assert plain["phenotype"] == built["phenotype"] and plain["history"] == built["history"]


@pytest.mark.skipif(shutil.which((sysconfig.get_config_var("CC") or "cc").split()[0]) is None,
                    reason="no C compiler: the package was installed as plain Python")
def test_the_build_compiled_the_hot_path():
    assert compiled.compiled() == list(compiled.MODULES)
    assert compiled.stale() == []


def test_an_edited_source_is_stale(tmp_path, monkeypatch):
    monkeypatch.setattr(compiled, "ROOT", tmp_path)
    (tmp_path / "setup.py").write_text("")
    source = compiled.source(compiled.MODULES[0])
    source.parent.mkdir(parents=True)
    source.write_text("")
    built = source.with_suffix(importlib.machinery.EXTENSION_SUFFIXES[0])
    built.write_bytes(b"")
    os.utime(built, (1, 1))
    assert compiled.stale() == [source]
    os.utime(built, None)
    assert compiled.stale() == []
    os.utime(built, (1, 1))
    os.utime(source, (0, 0))
    source.with_suffix(".pxd").write_text("")
    assert compiled.stale() == [source.with_suffix(".pxd")]
    other = compiled.source(compiled.MODULES[-1]).with_suffix(".pxd")  # declarations the first cimports
    other.parent.mkdir(parents=True, exist_ok=True)
    other.write_text("")
    assert compiled.stale() == [source.with_suffix(".pxd")]
    source.with_suffix(".pxd").write_text(f"from {compiled.MODULES[-1]} cimport Thing\n")
    os.utime(source.with_suffix(".pxd"), (0, 0))
    assert compiled.stale() == [other]
    (tmp_path / "setup.py").unlink()  # an installed package: sources and builds are written together
    assert compiled.stale() == []
