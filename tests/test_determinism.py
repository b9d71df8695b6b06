"""The same decisions on any machine (issue 20).

Two checks, for every module whose floats decide something (an action, a behaviour, a
target, a herd, a slot, a cow's move):

1. **No machine-dependent arithmetic.** A static scan: no float matrix product (``@``,
   ``dot``, ``einsum``, ``matmul``, ``linalg``: BLAS kernels sum in a per-CPU order) and
   no transcendental function of ``math`` or numpy (libm and SVML round per CPU); the
   decision code uses :mod:`herdteam.numerics`, built from IEEE's correctly rounded basic
   operations only. An integer-valued product may stay where its line says ``# exact:``.
2. **Margins.** The golden games of ``tests/policy_trace.py`` replayed under
   :func:`herdteam.numerics.other_rounding`, which moves every distance, angle, sine and
   cow vector by up to two units in the last place as a machine with another libm would:
   every action of both teams, every cow's move (the world's hash) and every score must
   stay the same. A decision whose margin (best against second best, or the distance to
   a threshold) is not an exact tie (resolved by an explicit rule) and is narrower than
   the last bits would flip under one of the seeds. The Q-tables themselves are not
   compared: their last bits follow the rounding by design.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from herdteam import numerics
from tests.policy_trace import CASES, trace

ROOT = Path(__file__).resolve().parents[1]
DECISION_CODE = [
    "herdteam/learning",
    "herdteam/tactics",
    "herdteam/opponents",
    "herdteam/baseline.py",
    "herdteam/cowmodel.py",
    "herdteam/teamview.py",
    "herdteam/experiments/goalsearch",
    "herdteam/experiments/metrics.py",
    "fake_massim/rules.py",
    "fake_massim/core.py",
    "fake_massim/batch.py",
    "fake_massim/board.py",
    "fake_massim/perceive.py",
]
TRANSCENDENTAL = {
    "hypot", "atan", "atan2", "arctan", "arctan2", "acos", "arccos", "asin", "arcsin",
    "sin", "cos", "tan", "sinh", "cosh", "tanh", "exp", "exp2", "expm1", "log", "log2",
    "log10", "log1p", "power", "pow", "dist", "degrees", "radians", "rad2deg", "deg2rad",
    "cbrt", "erf", "gamma", "lgamma",
}  # fmt: skip
PRODUCTS = {
    "dot", "vdot", "einsum", "matmul", "inner", "tensordot", "outer", "kron", "convolve",
    "correlate",
}  # fmt: skip


def _modules() -> list[Path]:
    out: list[Path] = []
    for entry in DECISION_CODE:
        path = ROOT / entry
        out.extend(sorted(path.rglob("*.py")) if path.is_dir() else [path])
    return out


def _offences(path: Path, where: str) -> list[str]:
    text = path.read_text()
    lines = text.splitlines()
    found: list[str] = []
    for node in ast.walk(ast.parse(text)):
        line = getattr(node, "lineno", 0)
        exact = line and "# exact:" in lines[line - 1]
        if isinstance(node, ast.BinOp | ast.AugAssign) and isinstance(node.op, ast.MatMult):
            if not exact:
                found.append(f"{where}:{line}: matrix product '@'")
        elif isinstance(node, ast.Attribute):
            mod = node.value.id if isinstance(node.value, ast.Name) else ""
            name = node.attr
            if mod == "math" and name in TRANSCENDENTAL:
                found.append(f"{where}:{line}: math.{name}")
            elif mod in ("np", "numpy") and (name in TRANSCENDENTAL or name in PRODUCTS):
                found.append(f"{where}:{line}: np.{name}")
            elif mod in ("np", "numpy") and name == "linalg":
                found.append(f"{where}:{line}: np.linalg")
            elif mod not in ("np", "numpy") and name in PRODUCTS - {"outer"}:
                found.append(f"{where}:{line}: .{name}()")
        elif isinstance(node, ast.ImportFrom) and node.module in ("math", "numpy"):
            bad = [a.name for a in node.names if a.name in TRANSCENDENTAL | PRODUCTS]
            if bad:
                found.append(f"{where}:{line}: from {node.module} import {', '.join(bad)}")
    return found


def test_decision_code_uses_no_machine_dependent_arithmetic() -> None:
    modules = _modules()
    assert len(modules) > 40  # the scan sees the packages (a moved folder fails here)
    offences = [o for m in modules for o in _offences(m, str(m.relative_to(ROOT)))]
    assert not offences, "\n".join(offences)


def test_the_scan_finds_what_it_forbids(tmp_path: Path) -> None:
    bad = tmp_path / "probe.py"
    bad.write_text(
        "import math\nimport numpy as np\n"
        "def f(a, b):\n"
        "    x = a @ b\n    y = np.dot(a, b)\n    z = a.dot(b)\n"
        "    w = math.hypot(1, 2) + np.arctan2(1, 2) + np.einsum('i,i', a, b)\n"
        "    ok = a @ b  # exact: integers\n"
        "    return x, y, z, w, ok\n"
    )
    got = _offences(bad, "probe.py")
    assert len(got) == 6, got
    assert not any(":8:" in g for g in got)


def test_numerics_are_accurate_and_symmetric() -> None:
    rng = np.random.default_rng(20)
    ys, xs = rng.normal(size=(2, 5000)) * 10.0 ** rng.uniform(-3, 3, size=(2, 5000))
    want = np.arctan2(ys, xs)
    got = numerics.atan2_np(ys, xs)
    assert np.abs(got - want).max() <= 4 * np.finfo(float).eps * np.pi
    assert [numerics.atan2(y, x) for y, x in zip(ys[:200], xs[:200], strict=True)] == list(
        got[:200]
    )
    for deg in (0.0, 30.0, 45.0, 50.0, 90.0, 135.0, -50.0, 180.0, 270.0):
        s, c = numerics.sincos_deg(deg)
        assert abs(s - np.sin(np.radians(deg))) < 1e-15
        assert abs(c - np.cos(np.radians(deg))) < 1e-15
    assert numerics.hypot(3.0, 4.0) == numerics.hypot(-4.0, 3.0) == 5.0
    assert numerics.angle_between(1.0, 0.0, -1.0, 0.0) == 180.0
    assert numerics.angle_between(2.0, 2.0, 1.0, 1.0) == 0.0


def test_nearest_int_rounds_halves_to_even_in_fixed_point() -> None:
    rng = np.random.default_rng(21)
    xs = rng.normal(size=3000) * 40.0
    assert [numerics.nearest_int(float(x)) for x in xs] == [round(float(x)) for x in xs]
    halves = np.arange(-6, 7) + 0.5
    assert [numerics.nearest_int(float(x)) for x in halves] == [round(float(x)) for x in halves]
    # within the fixed point's half unit of a half it is that half; beyond it, not
    assert [numerics.nearest_int(x) for x in (2.5 + 2.0**-22, 3.5 - 2.0**-22)] == [2, 4]
    assert [numerics.nearest_int(x) for x in (2.5 + 2.0**-19, 3.5 - 2.0**-19)] == [3, 3]


def test_other_rounding_moves_last_bits_only_and_keeps_ties() -> None:
    x = np.linspace(0.5, 50.0, 1000)
    plain = numerics.hypot_np(x, x)
    with numerics.other_rounding(7):
        moved = numerics.hypot_np(x, x)
        again = numerics.hypot_np(x.copy(), x.copy())
        scalar = [numerics.hypot(float(v), float(v)) for v in x[:50]]
    assert (moved != plain).sum() > 500  # most results move ...
    ulps = np.abs(moved.view(np.int64) - plain.view(np.int64))
    assert ulps.max() <= 2  # ... by at most two units in the last place
    assert np.array_equal(moved, again)  # equal results stay equal
    assert scalar == list(moved[:50])
    assert numerics.hypot(3.0, 4.0) == 5.0  # outside the block: exact again


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_no_decision_of_a_golden_game_hinges_on_the_last_bits(case: object) -> None:
    plain = trace(case)  # type: ignore[arg-type]
    seed = 1 + CASES.index(case)  # type: ignore[arg-type]
    with numerics.other_rounding(seed):
        moved = trace(case)  # type: ignore[arg-type]
    assert moved["actions"] == plain["actions"]
    for a, b in zip(moved["checkpoints"], plain["checkpoints"], strict=True):
        assert (a["step"], a["scores"], a["world"]) == (b["step"], b["scores"], b["world"])
    assert moved["herded"] == plain["herded"]
