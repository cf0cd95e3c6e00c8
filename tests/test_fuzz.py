"""Fuzzing: every shipped tree, grammar and scenario, mutated by a seeded mutator, through the commands.

Each case takes one shipped file and one mutation (truncation, byte flips, an attribute deleted or
duplicated, a huge or non-finite number, a control character, a byte-order mark, UTF-16 or UTF-32, an
element named beyond the BMP, a number in another script's digits, a grammar that makes no XML), writes the
mutant beside the original in a copy of the project (so relative paths and the palette still resolve),
and runs in-process ``check``, then ``fmt`` (trees), ``grammar check`` (grammars) or a tiny ``run``
(mutants of ``scenarios/tiny.xml``). Every command must end with exit 0 or 2, never a traceback, within a
per-case deadline; what ``check`` accepts, the next command accepts, and a scenario ``check`` refuses,
``run`` refuses before any work.

The suite runs a few hundred cases; ``pytest --long`` runs thousands (and a run for every accepted
scenario mutant, not only the first few).
"""

from __future__ import annotations

import random
import re
import shutil
import signal
from pathlib import Path

import pytest
from click.testing import CliRunner

from abte_dsl.cli import main

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = sorted(p.relative_to(ROOT) for pattern in ("trees/**/*.xml", "grammars/*.bnf", "tests/grammars/*.bnf",
                                                     "scenarios/*.xml") for p in ROOT.glob(pattern))
CASES, LONG_CASES = 300, 3000
RUNS, LONG_RUNS = 8, 10**6  # tiny runs per session: each takes a second or two
DEADLINE = {"run": 120}  # seconds per command; others 30


class Hang(BaseException):
    """The per-case deadline passed (a BaseException, so no ``except Exception`` in the code swallows it)."""


# ---------------------------------------------------------------------------------------------- mutations

NUMBER = re.compile(rb"(?<![\w.])-?\d+(?:\.\d+)?(?![\w.])")
ATTRIBUTE = re.compile(rb'\s[A-Za-z_][\w:.-]*="[^"]*"')


def truncate(data: bytes, rng: random.Random) -> bytes:
    return data[:rng.randrange(len(data))]


def flip_bytes(data: bytes, rng: random.Random) -> bytes:
    out = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        out[rng.randrange(len(out))] = rng.randrange(256)
    return bytes(out)


def _replace_one(pattern: re.Pattern, data: bytes, rng: random.Random, new) -> bytes:
    found = list(pattern.finditer(data))
    if not found:
        return data
    m = rng.choice(found)
    return data[:m.start()] + new(m.group()) + data[m.end():]


def delete_attribute(data: bytes, rng: random.Random) -> bytes:
    return _replace_one(ATTRIBUTE, data, rng, lambda attr: b"")


def duplicate_attribute(data: bytes, rng: random.Random) -> bytes:
    return _replace_one(ATTRIBUTE, data, rng, lambda attr: attr + attr)


def huge_number(data: bytes, rng: random.Random) -> bytes:
    huge = [b"9" * 400, b"-" + b"9" * 30, b"1" + b"0" * 5000, b"99999999999999999999", b"2147483648", b"-1", b"0"]
    return _replace_one(NUMBER, data, rng, lambda n: rng.choice(huge))


def non_finite(data: bytes, rng: random.Random) -> bytes:
    return _replace_one(NUMBER, data, rng, lambda n: rng.choice([b"nan", b"NaN", b"inf", b"-inf", b"1e999", b"-0"]))


def control_character(data: bytes, rng: random.Random) -> bytes:
    at = rng.randrange(len(data))
    char = rng.choice([b"\x00", b"\x01", b"\x1b", b"\x7f", b"\n", b"\r", b"\t", "\u2028".encode(), "\u200b".encode()])
    quote = data.find(b'"', at)  # inside an attribute value where there is one
    at = quote + 1 if quote >= 0 and rng.random() < 0.7 else at
    return data[:at] + char + data[at:]


def byte_order_mark(data: bytes, rng: random.Random) -> bytes:
    return b"\xef\xbb\xbf" + data


def utf16(data: bytes, rng: random.Random) -> bytes:
    return data.decode("utf-8", "replace").encode(rng.choice(["utf-16", "utf-16-le", "utf-16-be"]))


def utf32(data: bytes, rng: random.Random) -> bytes:
    return data.decode("utf-8", "replace").encode(rng.choice(["utf-32", "utf-32-le", "utf-32-be"]))


TAG = re.compile(rb"<([A-Za-z_][\w.-]*)")


def beyond_bmp_name(data: bytes, rng: random.Random) -> bytes:
    """An element (every start and end tag of that name), or a grammar's tag, renamed beyond the BMP."""
    names = sorted({m.group(1) for m in TAG.finditer(data)})
    if not names:
        return data
    name, new = rng.choice(names), rng.choice(["🚧", "𝔖equence", "Move𐀀", "😀😀"]).encode()
    return re.sub(rb"(</?)" + re.escape(name) + rb"(?=[\s/>])", lambda m: m.group(1) + new, data)


def unicode_digits(data: bytes, rng: random.Random) -> bytes:
    """A number's digits in another script (int() and float() would read them), in an XML file: in a
    grammar a digit is only text of its terminals, which a string-match grammar may hold."""
    if b"::=" in data:
        return data
    zero = rng.choice([0x660, 0xFF10, 0x966, 0x1D7CE])  # Arabic-Indic, fullwidth, Devanagari, mathematical bold
    return _replace_one(NUMBER, data, rng, lambda n: re.sub(
        rb"\d", lambda d: chr(zero + int(d.group())).encode(), n))


def no_xml_grammar(data: bytes, rng: random.Random) -> bytes:
    """A grammar whose terminals hold no XML (a grammar for another problem), or a scenario that names one."""
    if b"::=" in data:
        return re.sub(rb'"(?:[^"\\]|\\.)*"', b'"x"', data)
    other = rng.choice([b"string_match.bnf", b"symbolic_regression.bnf", b"boolean.bnf"])
    return re.sub(rb'grammar="[^"]*"', b'grammar="../tests/grammars/' + other + b'"', data)


MUTATIONS = (truncate, flip_bytes, delete_attribute, duplicate_attribute, huge_number, non_finite,
             control_character, byte_order_mark, utf16, utf32, beyond_bmp_name, unicode_digits, no_xml_grammar)


def mutant(case: int) -> tuple[Path, str, bytes]:
    """Case ``case``: (the shipped file, the mutations applied, the mutant's bytes); seeded by the case."""
    rng = random.Random(f"fuzz:{case}")
    source = SHIPPED[case % len(SHIPPED)]
    data = (ROOT / source).read_bytes()
    chosen = [rng.choice(MUTATIONS) for _ in range(1 if rng.random() < 0.7 else 2)]
    for mutation in chosen:
        data = mutation(data, rng) if data else data
    return source, "+".join(m.__name__ for m in chosen), data


# ---------------------------------------------------------------------------------------------- running

def pytest_generate_tests(metafunc):
    if "case" in metafunc.fixturenames:
        long = metafunc.config.getoption("--long", default=False)
        metafunc.parametrize("case", range(LONG_CASES if long else CASES))


@pytest.fixture(scope="session")
def project(tmp_path_factory) -> Path:
    """A copy of the project's trees, grammars and scenarios, where mutants are written."""
    copy = tmp_path_factory.mktemp("fuzz")
    for folder in ("trees", "grammars", "scenarios", "tests/grammars"):
        shutil.copytree(ROOT / folder, copy / folder)
    return copy


@pytest.fixture(scope="session")
def runs_left(request) -> list[int]:
    return [LONG_RUNS if request.config.getoption("--long", default=False) else RUNS]


def invoke(command: str, *args: str):
    """The command in-process, with a deadline; fails the test on a hang, a traceback or an odd exit."""
    def expire(signum, frame):
        raise Hang()

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, DEADLINE.get(command, 30))
    try:
        result = CliRunner().invoke(main, [*command.split(), *args])
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    assert not isinstance(result.exception, Hang), f"{command} hung"
    crash = result.exception if not isinstance(result.exception, SystemExit) else None
    assert crash is None, f"{command}: traceback {type(crash).__name__}: {crash}\n{result.stderr}"
    assert result.exit_code in (0, 2), f"{command}: exit {result.exit_code}\n{result.stderr}"
    if result.exit_code == 2:
        assert result.stderr.strip(), f"{command}: exit 2 without a message"
    return result


def test_mutant(case: int, project: Path, runs_left: list[int]):
    source, how, data = mutant(case)
    path = project / source.parent / f"fuzz-{case}{source.suffix}"
    path.write_bytes(data)
    checked = invoke("check", str(path))
    accepted = checked.exit_code == 0
    if source.suffix == ".bnf":
        later = invoke("grammar check", str(path), "--samples", "3")
    elif source.parts[0] == "trees" and source.name != "nodes.xml":
        later = invoke("fmt", str(path))
    elif source.name == "tiny.xml" and accepted and runs_left[0] > 0:
        runs_left[0] -= 1
        later = invoke("run", str(path), "--out", str(project / f"out-{case}"), "--no-images")
    elif source.name == "tiny.xml" and not accepted:  # what check refuses, run refuses before any work
        later = invoke("run", str(path), "--out", str(project / f"out-{case}"), "--no-images")
        assert later.exit_code == 2 and not (project / f"out-{case}").exists(), f"{how} of {source}: {later.stderr}"
        return
    else:
        return
    assert later.exit_code == 0 or not accepted, f"{how} of {source}: check accepts it, then:\n{later.stderr}"


def test_every_mutation_is_drawn():
    drawn = {name for case in range(CASES) for name in mutant(case)[1].split("+")}
    assert drawn == {m.__name__ for m in MUTATIONS}
    assert {mutant(case)[0] for case in range(CASES)} == set(SHIPPED)
