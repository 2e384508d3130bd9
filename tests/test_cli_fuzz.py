"""The CLI under mutated scene files: never a traceback, only exit 0 or 2 (1 for a real fall or
collision), and a refusal is one line naming the file.

Each case takes a shipped scene, applies one or two random mutations (a key deleted or
duplicated, a value replaced by a wrong type, NaN, inf, 1e308, 1e-300, a negative or huge
number, a deep nesting, a huge array, an unknown key, or garbage bytes in the text) and runs it
in-process through :func:`app.commands.cli.main`: ``scene check`` for every case, ``play --model
step --steps 3 --json`` for a share of them. The generator is seeded, so a failure names a case
that can be replayed.
"""

import json
import math
import random
import tomllib
from importlib import resources

import pytest

from app.commands.cli import main
from app.scenes.scene import shipped_scenes

SCENES = resources.files("static_scenes")
CASES = 360
PLAYED = 4  # every 4th case is also played
DEEP = "__deep_nesting__"

NUMBERS = [
    math.nan,
    math.inf,
    -math.inf,
    1e308,
    -1e308,
    1e-300,
    -1e-300,
    0.0,
    -1.0,
    -0.2,
    1e9,
    2**63 - 1,
    -(2**63),
    5e-324,
]
OTHER_TYPES = ["text", "", True, False, [], [1.0], [[1.0, 2.0]], {}, {"x": 1.0}]


def _toml_value(v) -> str:
    """An independent TOML writer for the mutated documents (inline tables everywhere)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)  # repr gives inf, -inf, 1e-300
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v).replace("\x7f", "\\u007f")
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    return "[" + ", ".join(_toml_value(x) for x in v) + "]"


def _key(k: str) -> str:
    return k if k.replace("_", "").isalnum() else json.dumps(k)


def _to_toml(doc: dict) -> str:
    return "\n".join(f"{_key(k)} = {_toml_value(v)}" for k, v in doc.items()) + "\n"


def _slots(node, out):
    """Every (container, key or index) of the document, depth first."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for k, v in list(items):
        out.append((node, k))
        if isinstance(v, dict | list):
            _slots(v, out)
    return out


def _mutate_doc(doc: dict, rng: random.Random) -> str:
    """One mutation of the parsed document; returns what it did."""
    where, key = rng.choice(_slots(doc, []))
    old = where[key]
    op = rng.choice(["delete", "number", "type", "scale", "deep", "huge", "unknown", "negate"])
    if op == "delete":
        if isinstance(where, list):
            where.pop(key)
        else:
            del where[key]
    elif op == "number":
        where[key] = rng.choice(NUMBERS)
    elif op == "type":
        where[key] = rng.choice(OTHER_TYPES)
    elif op == "scale" and isinstance(old, int | float) and not isinstance(old, bool):
        where[key] = old * rng.choice([1e-300, 1e-9, 1e6, 1e300])
    elif op == "negate" and isinstance(old, int | float) and not isinstance(old, bool):
        where[key] = -old
    elif op == "deep":
        where[key] = DEEP
    elif op == "huge":
        n = rng.choice([10_001, 50_000])
        where[key] = [[float(i), 0.0] for i in range(n)] if rng.random() < 0.5 else [1.0] * n
    else:
        target = where if isinstance(where, dict) else doc
        target[rng.choice(["colour", "semi_axes_", "Kind", "é"])] = 1.0
        return f"unknown key next to {key!r}"
    return f"{op} at {key!r} (was {str(old)[:40]})"


def _mutate_text(text: str, rng: random.Random) -> tuple[str, str]:
    lines = text.splitlines()
    op = rng.choice(["duplicate", "garbage", "truncate", "control"])
    i = rng.randrange(len(lines))
    if op == "duplicate":  # a repeated key (or table header)
        lines.insert(i, lines[i])
    elif op == "garbage":
        junk = bytes(rng.randrange(256) for _ in range(rng.randint(1, 12)))
        lines[i] = lines[i] + junk.decode("latin-1")
    elif op == "truncate":
        return text[: rng.randrange(len(text))], "truncate"
    else:
        lines[i] = lines[i][: len(lines[i]) // 2] + "\x00\x1b[2J" + lines[i][len(lines[i]) // 2 :]
    return "\n".join(lines) + "\n", f"{op} line {i}"


def _case(seed: int) -> tuple[bytes, str]:
    rng = random.Random(seed)
    name = rng.choice(shipped_scenes())
    doc = tomllib.loads(SCENES.joinpath(f"{name}.toml").read_text("utf-8"))
    what = [name]
    for _ in range(rng.choice([1, 1, 2])):
        if rng.random() < 0.8 and doc:
            what.append(_mutate_doc(doc, rng))
    text = _to_toml(doc).replace(json.dumps(DEEP), "[" * 600 + "]" * 600)
    if rng.random() < 0.25:
        text, op = _mutate_text(text, rng)
        what.append(op)
    data = text.encode("utf-8", "surrogateescape")
    if "garbage" in what[-1]:  # raw bytes, not their UTF-8 spelling
        data = text.encode("latin-1", "replace")
    return data, "; ".join(what)


def _run(capsys, argv: list[str]) -> tuple[int, str, str]:
    code = main(argv)  # any exception escaping main is a failure of this test
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("block", range(CASES // 40))
def test_mutated_scenes_exit_0_or_2_with_one_line(block, tmp_path, capsys):
    codes = {0: 0, 1: 0, 2: 0}
    for seed in range(block * 40, (block + 1) * 40):
        data, what = _case(seed)
        path = tmp_path / f"case{seed}.toml"
        path.write_bytes(data)
        runs = [["scene", "check", str(path)]]
        if seed % PLAYED == 0:
            runs.append(["play", str(path), "--model", "step", "--steps", "3", "--json"])
        for argv in runs:
            code, out, err = _run(capsys, argv)
            context = f"seed {seed} ({what}), {argv[0]}: exit {code}, stderr {err!r}"
            assert code in (0, 1, 2), context
            codes[code] += 1
            if code == 2:
                assert err.startswith(f"stepsafe: error: {path}: "), context
                assert err.count("\n") == 1 and err.endswith("\n"), context
                assert out == "", context
            else:
                assert err == "", context
            if code == 1:  # only a real collision or fall
                summary = json.loads(out)
                assert summary["collisions"] or summary["falls"], context
    assert codes[2] > 0  # the mutations do reach the validator


def test_mutations_cover_valid_and_refused_scenes(tmp_path, capsys):
    """The generator is not all-refusals: some mutated scenes stay valid (e.g. a deleted
    optional key) and still run."""
    codes = []
    for seed in range(0, 120):
        data, _ = _case(seed)
        path = tmp_path / "c.toml"
        path.write_bytes(data)
        codes.append(_run(capsys, ["scene", "check", str(path)])[0])
    assert codes.count(0) >= 10 and codes.count(2) >= 60
