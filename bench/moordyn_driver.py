"""The MoorDyn v2 side of the benchmarks (shared by ``bench_moordyn.py`` and ``bench_transient.py``).

The benchmark line: l = 100 m between two fixed points at equal height
80 m apart, w = 500 N/m (g = 9.81, lam = w / g), EA = 5e7 N, in air:
created at 0.999 x chord and lengthened to l with
``SetLineUnstretchedLength``, RK4 at ``dt = dt_factor dl / c``
(c = sqrt(EA / lam), MoorDyn's own time step ``dtM``); internal damping BA
given as the damping ratio ``zeta`` of the grid-scale axial mode
(MoorDyn's negative-BA formula, BA = zeta dl sqrt(EA lam), evaluated for
the final dl), and drag ``kd = rho Cd d`` in a fluid of air's density with
the line's mass raised by the displaced air (net weight exactly w, added
mass 0).
"""

from __future__ import annotations

import math
import os
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np

L, CHORD, W, G, EA = 100.0, 80.0, 500.0, 9.81, 5e7
LAM = W / G
AIR = 1.225  # kg/m^3, the fluid MoorDyn's drag acts in
WAVE_SPEED = math.sqrt(EA / LAM)


def moordyn_dt(N: int, dt_factor: float = 0.7) -> float:
    """MoorDyn's time step ``dt_factor dl / c``."""
    return dt_factor * (L / N) / WAVE_SPEED


def moordyn_input(N: int, zeta: float, kd: float, dt_factor: float = 0.7) -> str:
    """The MoorDyn input file of the benchmark line with N segments."""
    dl = L / N
    dt = moordyn_dt(N, dt_factor)
    d = 0.1
    area = math.pi / 4 * d * d
    ba = zeta * dl * math.sqrt(EA * LAM)  # MoorDyn's negative-BA formula, for the lengthened line
    cd = kd / (AIR * d)
    mass = LAM + AIR * area  # net weight in the fluid is exactly w
    return f"""--------------------- MoorDyn Input File ------------------------------------
catenaria bench: stiff line released from slack
----------------------- LINE TYPES ------------------------------------------
TypeName   Diam    Mass/m     EA         BA/-zeta    EI   Cd     Ca   CdAx   CaAx
(name)     (m)     (kg/m)     (N)        (N-s/-)     (N-m^2) (-)  (-)  (-)    (-)
line       {d!r}   {mass!r}   {EA!r}     {ba!r}      0    {cd!r} 0    0      0
---------------------- POINT PROPERTIES --------------------------------
ID    Type      X       Y       Z       Mass   Volume  CdA    Ca
(#)   (-)       (m)     (m)     (m)     (kg)   (m^3)   (m^2)  (-)
1     Fixed     0       0       0       0      0       0      0
2     Fixed     {CHORD!r} 0     0       0      0       0      0
---------------------- LINES ----------------------------------------
ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#)   (name)     (#)      (#)       (m)       (-)     (-)
1     line       1        2         {0.999 * CHORD!r}  {N}  -
---------------------- OPTIONS -----------------------------------------
0             writeLog
{dt!r}        dtM
{G!r}         g
{AIR!r}       WtrDnsty
100000        WtrDpth
0             TmaxIC
RK4           tScheme
1             disableOutput
1             disableOutTime
------------------------- need this line --------------------------------------
"""


class Quiet:
    """MoorDyn's C++ core prints to file descriptor 1; keep it out of the tables."""

    def __enter__(self):
        sys.stdout.flush()
        self.saved = os.dup(1)
        self.null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(self.null, 1)

    def __exit__(self, *exc):
        os.dup2(self.saved, 1)
        os.close(self.null)
        os.close(self.saved)


class Line:
    """A running MoorDyn system holding the benchmark line (from :func:`open_line`)."""

    def __init__(self, system, line, N: int) -> None:
        self.system, self.line, self.N = system, line, N
        self.t = 0.0

    def step(self, dt: float) -> None:
        """Advance by ``dt`` (MoorDyn takes its own fixed steps inside)."""
        import moordyn

        with Quiet():
            moordyn.Step(self.system, [], [], self.t, dt)
        self.t += dt

    def positions_xz(self) -> np.ndarray:
        import moordyn

        return np.array([moordyn.GetLineNodePos(self.line, i) for i in range(self.N + 1)])[:, [0, 2]]

    def max_speed(self) -> float:
        import moordyn

        return max(float(np.linalg.norm(moordyn.GetLineNodeVel(self.line, i))) for i in range(self.N + 1))

    def end_tension(self) -> float:
        """The tension at end b (node N)."""
        import moordyn

        return float(np.linalg.norm(moordyn.GetLineNodeTen(self.line, self.N)))

    def max_tension(self) -> float:
        """The largest node tension along the line."""
        import moordyn

        return max(float(np.linalg.norm(moordyn.GetLineNodeTen(self.line, i))) for i in range(self.N + 1))


@contextmanager
def open_line(N: int, zeta: float, kd: float, workdir: Path, dt_factor: float = 0.7) -> Iterator[Line]:
    """Create, initialise and lengthen the line; closed on exit."""
    import moordyn

    path = workdir / f"md_{N}_{zeta}_{kd}_{dt_factor}.txt"
    path.write_text(moordyn_input(N, zeta, kd, dt_factor))
    with Quiet():
        system = moordyn.Create(str(path))
        moordyn.Init(system, [], [])
    line = moordyn.GetLine(system, 1)
    moordyn.SetLineUnstretchedLength(line, L)
    try:
        yield Line(system, line, N)
    finally:
        with Quiet():
            moordyn.Close(system)
