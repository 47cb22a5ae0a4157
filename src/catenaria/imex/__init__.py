"""The one-step scheme for the elastic string's wave-dominated phases (``run.method = "imex"``), compiled.

The package keeps the name of the implicit-explicit scheme it started as;
the step is now linearly implicit in every force.

* :mod:`.forces` -- the one adapter between the chain's physics and the
  scheme: the forces with each segment on a given branch of the law, their
  damping and stiffness blocks; which phases the scheme can take;
* :mod:`.scheme` -- ROS34PW2: a Rosenbrock W-method, third order,
  L-stable, one block-tridiagonal factorisation per step, an embedded error
  estimate and step control, the slack/taut switches located, all in one
  numba call per output interval;
* :mod:`.capture` -- backward Euler with the slack/taut snaps captured at
  the steps' ends (semismooth Newton), a step count independent of N: the
  snap phase of ``run.method = "settle"``;
* :mod:`.phase` -- the driver :func:`catenaria.integrate.simulate` calls for
  ``run.method = "imex"``, ``"auto"`` or ``"settle"``: outputs, settling and
  the switch to IDA once the line is nearly at rest.
"""
