"""The team's keys: made private, read back with a clear error for every way a key can be wrong."""

from __future__ import annotations

import os
import stat

import pytest

pytest.importorskip("zmq")

from abte_dsl.command.keys import make_keys, read_keys  # noqa: E402
from abte_dsl.errors import AbteError  # noqa: E402

TEAM = ("R1-1", "R4-1")


@pytest.fixture()
def folder(tmp_path):
    return make_keys(tmp_path / "keys", TEAM)


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_keys_are_private_from_the_start(folder):
    assert mode(folder) == 0o700
    assert sorted(p.name for p in folder.iterdir()) == ["R1-1.key", "R1-1.key_secret", "R4-1.key", "R4-1.key_secret"]
    assert {mode(p) for p in folder.iterdir()} == {0o600}


def test_a_robot_reads_its_pair_and_the_team_s_public_keys(folder):
    keys = read_keys(folder, "R1-1", TEAM)
    other = read_keys(folder, "R4-1", TEAM)
    assert keys.team == other.team and set(keys.team) == set(TEAM)
    assert keys.robot_of(other.public) == "R4-1" and keys.robot_of(b"x" * 40) is None
    assert keys.secret.decode() not in repr(keys) and len(keys.secret) == 40


def test_a_key_is_never_replaced(folder):
    with pytest.raises(AbteError, match="a key already exists here"):
        make_keys(folder, TEAM)


def break_keys(folder, how):
    if how == "folder":
        return folder / "nowhere"
    if how == "secret":
        (folder / "R1-1.key_secret").unlink()
    elif how == "public":
        (folder / "R4-1.key").unlink()
    elif how == "mode":
        os.chmod(folder / "R1-1.key_secret", 0o640)
    elif how == "garbage":
        (folder / "R4-1.key").write_text("public-key = \"short\"\n")
    elif how == "empty":
        (folder / "R1-1.key_secret").write_text("# nothing\n")
    elif how == "swapped":
        (folder / "R1-1.key").write_bytes((folder / "R4-1.key").read_bytes())
    return folder


BROKEN = [
    ("folder", "nowhere: no such key folder (abte team keys DIR SCENARIO makes a key pair for every robot of the team)"),
    ("secret", "R1-1.key_secret: no secret key file (abte team keys DIR SCENARIO makes"),
    ("public", "R4-1.key: no public key file"),
    ("mode", "R1-1.key_secret: secret key is readable by other users (mode 0640) (chmod 600 "),
    ("garbage", "R4-1.key: not a CURVE key file (no valid public key)"),
    ("empty", "R1-1.key_secret: not a CURVE key file (no public-key line)"),
    ("swapped", "R1-1.key_secret: this secret key is not the one R1-1.key names"),
]


@pytest.mark.parametrize("how, message", BROKEN, ids=[b[0] for b in BROKEN])
def test_a_wrong_or_missing_key_is_a_clear_error(folder, how, message):
    with pytest.raises(AbteError) as err:
        read_keys(break_keys(folder, how), "R1-1", TEAM)
    assert message in str(err.value)
