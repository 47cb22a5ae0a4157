"""Implicit-explicit (IMEX) time stepping of the elastic string's wave-dominated phases, compiled.

* :mod:`.forces` -- the one adapter between the chain's compiled kernels and
  the scheme: the velocity-independent forces (springs, gravity) and the
  damping blocks that make the rest linear in the velocities; which phases
  the scheme can take;
* :mod:`.scheme` -- ARS(2,2,2): springs and gravity explicit, damping
  implicit (one block-tridiagonal solve per stage), second order, with an
  embedded error estimate and step control, all in one numba call per
  output interval;
* :mod:`.phase` -- the driver :func:`catenaria.integrate.simulate` calls for
  ``run.method = "imex"`` or ``"auto"``: outputs, settling and the switch
  to IDA once the motion is stiff-dominated.
"""
