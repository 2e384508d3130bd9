"""Random CBF-CLF programs (14)/(17) and an independent brute-force oracle for them.

Used by ``tests/test_cbf_clf_agreement.py``; also a script that counts, per solver path, the
programs on which a path disagrees with the exact path (status, or u beyond ``U_TOL``)::

    PYTHONPATH=$PWD python tests/cbf_oracle.py --programs 3000 --seed 1

The programs come from the paper's systems (18) and (19) at random states with
``|x| <= 1e3`` (log-uniform magnitude), random barrier (exponential, reciprocal or none),
``gamma``, ``c3``, ``p <= 1e6`` and input box: the range the solver paths must agree on.

The oracle knows nothing of the solvers: the feasible interval from the rows, then the cost
``phi(u) = u^2 + p max(0, clf(u))^2`` (d eliminated) on a dense grid, then bisection on the
sign of phi' around the best grid point (phi is convex, so that bracket holds the minimizer).
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass

import numpy as np

from controllers.cbf import (
    CbfClfConfig,
    CbfClfController,
    CbfClfProgram,
    ExponentialCBF,
    QuadraticCLF,
    ReciprocalCBF,
    Status,
)
from controllers.cbf.paper_examples import D_18, safe_set_18, system_18, system_19
from controllers.cbf.solvers import SOLVERS

PATHS = ("dpp", "rebuilt", "clarabel", "nlp", "exact")
U_TOL = 1e-6  # agreement in u: |u - u_exact| <= U_TOL * max(1, |u_exact|)
ORACLE_TOL = 1e-9  # the exact path against the brute-force oracle, in the same measure
P_VALUES = (0.0, 0.1, 1.0, 100.0, 1e4, 1e6)
SYSTEMS = {"eq18": system_18, "eq19": system_19}


@dataclass(frozen=True)
class Case:
    """One random program's settings (enough to rebuild it)."""

    system: str
    barrier: str  # "exponential", "reciprocal" or "none"
    gamma: float
    c3: float
    p: float
    u_min: float
    u_max: float
    x: tuple[float, float]

    def controller(self, solver: str) -> CbfClfController:
        system = SYSTEMS[self.system]()
        clf = QuadraticCLF.from_dare(system.jacobian(np.zeros(2)), D_18, c3=self.c3)
        kind = {"exponential": ExponentialCBF, "reciprocal": ReciprocalCBF}.get(self.barrier)
        barrier = None if kind is None else kind(safe_set_18(), self.gamma)
        config = CbfClfConfig(p=self.p, u_min=self.u_min, u_max=self.u_max)
        return CbfClfController(system, clf, barrier, config, solver=solver)

    def program(self) -> CbfClfProgram:
        return self.controller("exact").build_problem(np.array(self.x))


def random_case(rng: np.random.Generator) -> Case:
    """A case in the agreement range: |x| <= 1e3, p <= 1e6, boxes of width 0.1 to 100."""
    radius = 10.0 ** rng.uniform(-1.0, 3.0)
    angle = rng.uniform(0.0, 2.0 * math.pi)
    width = 10.0 ** rng.uniform(-1.0, 2.0)
    u_min = rng.uniform(-1.0, 0.2) * width
    return Case(
        system=str(rng.choice(list(SYSTEMS))),
        barrier=str(rng.choice(["exponential", "exponential", "reciprocal", "none"])),
        gamma=float(rng.uniform(0.05, 1.0)),
        c3=float(rng.choice([0.1, 1.0])),
        p=float(rng.choice(P_VALUES)),
        u_min=float(u_min),
        u_max=float(u_min + width),
        x=(radius * math.cos(angle), radius * math.sin(angle)),
    )


def phi(program: CbfClfProgram, u: float) -> float:
    """The program's cost with d eliminated, ``u^2 + p max(0, clf(u))^2``."""
    L, q, r = program.clf.L[:, 0], float(program.clf.q[0]), program.clf.r
    c = float(L @ L) * u * u + q * u + r
    return u * u + program.p * max(0.0, c) ** 2


def feasible_interval(program: CbfClfProgram) -> tuple[float, float] | None:
    """The inputs allowed by the box and the barrier row (convex form), None if empty."""
    if not program.defined:
        return None
    lo, hi = float(program.u_min[0]), float(program.u_max[0])
    if program.cbf is not None:
        qb, rb = float(program.cbf.q[0]), program.cbf.r
        if qb > 0:
            hi = min(hi, -rb / qb)
        elif qb < 0:
            lo = max(lo, -rb / qb)
        elif rb > 0:
            return None
    return (lo, hi) if lo <= hi else None


def dphi(program: CbfClfProgram, u: float) -> float:
    """``phi'(u) = 2 u + 2 p max(0, clf(u)) clf'(u)`` (increasing: phi is strictly convex)."""
    L, q, r = program.clf.L[:, 0], float(program.clf.q[0]), program.clf.r
    a2 = float(L @ L)
    c = a2 * u * u + q * u + r
    return 2.0 * u + 2.0 * program.p * max(0.0, c) * (2.0 * a2 * u + q)


def brute_force(program: CbfClfProgram, grid: int = 2001) -> float | None:
    """argmin of phi over the feasible interval, None if it is empty.

    The best of a dense grid brackets the minimizer between its neighbours (phi is convex);
    bisection on the sign of phi' then narrows the bracket to rounding (plain bisection, no
    Newton step: nothing shared with the exact path's method).
    """
    interval = feasible_interval(program)
    if interval is None:
        return None
    lo, hi = interval
    us = np.linspace(lo, hi, grid)
    L, q, r = program.clf.L[:, 0], float(program.clf.q[0]), program.clf.r
    c = np.maximum(0.0, float(L @ L) * us * us + q * us + r)
    i = int(np.argmin(us * us + program.p * c * c))  # phi on the grid
    a, b = float(us[max(i - 1, 0)]), float(us[min(i + 1, grid - 1)])
    if dphi(program, a) >= 0.0:
        return a  # only possible at the interval's lower end
    if dphi(program, b) <= 0.0:
        return b
    for _ in range(200):
        mid = 0.5 * (a + b)
        if not a < mid < b:
            break
        if dphi(program, mid) > 0.0:
            b = mid
        else:
            a = mid
    return min((a, b), key=lambda u: phi(program, u))


def disagreement(program: CbfClfProgram, raw, exact) -> str | None:
    """Why a path's answer differs from exact's (status, or u beyond U_TOL), or None."""
    if raw.status is not exact.status:
        return f"status {raw.status.value} vs {exact.status.value}"
    if exact.status is Status.OPTIMAL:
        u, u_ex = float(raw.u[0]), float(exact.u[0])
        if abs(u - u_ex) > U_TOL * max(1.0, abs(u_ex)):
            return f"u {u:.9g} vs {u_ex:.9g}"
    return None


def solve_raw(solver, program: CbfClfProgram):
    """What CbfClfController.solve asks of a solver path (the undefined case decided before)."""
    from controllers.cbf.solvers import RawSolution

    if not program.defined:
        return RawSolution(Status.INFEASIBLE, None, "undefined")
    return solver.solve(program)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--programs", type=int, default=3000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--fresh", action="store_true", help="a fresh solver per program")
    parser.add_argument("--show", type=int, default=3, help="examples shown per path")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    solvers = {name: SOLVERS[name](n=2, m=1) for name in PATHS}
    counts = {name: 0 for name in PATHS}
    kinds: dict[str, dict[str, int]] = {name: {} for name in PATHS}
    examples: dict[str, list[str]] = {name: [] for name in PATHS}
    oracle_bad = feasible = 0
    for _ in range(args.programs):
        case = random_case(rng)
        program = case.program()
        exact = solve_raw(solvers["exact"], program)
        ref = brute_force(program)
        feasible += ref is not None
        if (ref is None) != (exact.status is not Status.OPTIMAL) or (
            ref is not None and abs(float(exact.u[0]) - ref) > ORACLE_TOL * max(1.0, abs(ref))
        ):
            oracle_bad += 1
        for name in PATHS:
            solver = SOLVERS[name](n=2, m=1) if args.fresh else solvers[name]
            why = disagreement(program, solve_raw(solver, program), exact)
            if why is not None:
                counts[name] += 1
                kind = why.split()[0] if why.startswith("u") else why
                kinds[name][kind] = kinds[name].get(kind, 0) + 1
                if len(examples[name]) < args.show:
                    examples[name].append(f"{case} -> {why}")
    print(
        f"{args.programs} programs (seed {args.seed}), {feasible} feasible; exact vs brute "
        f"force: {oracle_bad} disagreements"
    )
    for name in PATHS:
        print(f"{name:<9} {counts[name]:>5} disagreements  {kinds[name]}")
        for ex in examples[name]:
            print(f"    {ex}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
