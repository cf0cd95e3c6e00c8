"""The team's keys: one CURVE key pair per robot (pyzmq's ``zmq.auth`` certificates), made once, read
with checks, never shown.

A robot proves who it is by its secret key and trusts only the team's public keys, so a process on the
same machine without a key can neither send to a robot nor read what robots say (:mod:`.netbus`). The
folder :func:`make_keys` writes holds, per robot, ``<id>.key`` (its public key, for every robot of the
team) and ``<id>.key_secret`` (its secret key, for that robot alone); the folder is made 0700 and every
file 0600 before anything is written to it, so no other user can read a key even for a moment. To start
robots on several hosts, copy every ``.key`` file to every host and each ``.key_secret`` only to its
robot's host.

:func:`read_keys` is what a robot runs at start: a missing folder or file, a key readable by other users,
a file that holds no key, or a secret key that is not the one its public key names is an
:class:`~abte_dsl.errors.AbteError` naming the file, never a traceback and never the key itself.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import AbteError, Position

PUBLIC, SECRET = ".key", ".key_secret"
MAX_KEY_BYTES = 64 * 1024  # a certificate is a few hundred bytes
HINT = "abte team keys DIR SCENARIO makes a key pair for every robot of the team"


@dataclass(frozen=True)
class TeamKeys:
    """One robot's key pair and every team robot's public key (Z85 text, as ``zmq.auth`` stores them).

    ``repr`` never shows the secret key, so a key cannot reach a log by accident."""

    robot: str
    public: bytes
    secret: bytes = field(repr=False)
    team: Mapping[str, bytes] = field(repr=False)

    def robot_of(self, public: bytes) -> str | None:
        """The team robot whose public key this is (Z85), or None."""
        return next((r for r, key in self.team.items() if key == public), None)


def make_keys(folder: str | Path, robots: Iterable[str]) -> Path:
    """A fresh key pair for each of ``robots`` in ``folder`` (made 0700 if missing); each file 0600.

    An existing key is never replaced: a robot keeps its identity until the user removes its files."""
    import zmq.auth

    folder = Path(folder)
    robots = list(robots)
    taken = [f for r in robots for f in (folder / f"{r}{PUBLIC}", folder / f"{r}{SECRET}") if f.exists()]
    if taken:
        raise AbteError("a key already exists here", Position(str(taken[0])),
                        "remove the team's old keys, or choose another folder")
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        os.chmod(folder, 0o700)
        old = os.umask(0o077)  # the files are born 0600, so no other user reads one, not even for a moment
        try:
            for robot in robots:
                for path in zmq.auth.create_certificates(folder, robot):
                    os.chmod(path, 0o600)
        finally:
            os.umask(old)
    except OSError as err:
        raise AbteError(f"cannot write the team's keys: {err.strerror}", Position(str(folder))) from None
    return folder


def read_keys(folder: str | Path, robot: str, team: Iterable[str]) -> TeamKeys:
    """``robot``'s key pair and the public key of every robot of ``team``, from ``folder``."""
    folder = Path(folder)
    if not folder.is_dir():
        raise AbteError("no such key folder", Position(str(folder)), HINT)
    public, secret = _load(folder / f"{robot}{SECRET}", secret=True)
    keys = {r: _load(folder / f"{r}{PUBLIC}")[0] for r in team}
    if keys.get(robot, public) != public:
        raise AbteError(f"this secret key is not the one {robot}.key names", Position(str(folder / f"{robot}{SECRET}")),
                        f"{robot}.key and {robot}.key_secret must come from the same abte team keys run")
    return TeamKeys(robot, public, secret, keys)


def _load(path: Path, secret: bool = False) -> tuple[bytes, bytes | None]:
    """(public, secret) from a certificate file, after checking it is a small private regular file."""
    import zmq.auth

    where = Position(str(path))
    try:
        info = path.stat()
    except FileNotFoundError:
        raise AbteError(f"no {'secret' if secret else 'public'} key file", where, HINT) from None
    except OSError as err:
        raise AbteError(f"cannot read key file: {err.strerror}", where) from None
    if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_KEY_BYTES:
        raise AbteError("not a key file", where, HINT)
    if secret and info.st_mode & 0o077:
        raise AbteError(f"secret key is readable by other users (mode {stat.S_IMODE(info.st_mode):04o})", where,
                        f"chmod 600 {path}")
    try:
        public, secret_key = zmq.auth.load_certificate(path)
    except (OSError, ValueError):
        raise AbteError("not a CURVE key file (no public-key line)", where, HINT) from None
    if not _z85_key(public) or (secret and not _z85_key(secret_key)):
        raise AbteError(f"not a CURVE key file (no valid {'secret' if secret else 'public'} key)", where, HINT)
    return public, secret_key


def _z85_key(text: bytes | None) -> bool:
    """Whether ``text`` is a 32-byte key in Z85 (40 characters)."""
    from zmq.utils import z85

    if text is None or len(text) != 40:
        return False
    try:
        return len(z85.decode(text)) == 32
    except (ValueError, KeyError, TypeError):
        return False
