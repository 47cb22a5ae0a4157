"""The two string models as objects: what each one holds, so no caller compares a model's name.

* :data:`ELASTIC` -- the paper's elastic string (eq 9): springs between
  nodes, any increasing tension law, tension-only if asked;
* :data:`REDISTRIBUTION` -- the inextensible wire with mass redistribution
  (eq 63-67): linear springs plus a uniform multiplier ``Theta`` that holds
  the total length (the chain's :class:`~catenaria.discretisation.constraint.LengthConstraint`).

The case keeps the name (``string.model``, a TOML string); everything
else asks :func:`model_of` for the object. The closed forms of
:mod:`catenaria.statics.closed_forms` stay pure functions keyed by the name.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class StringModel:
    """What a string model is made of.

    Attributes
    ----------
    name : str
        The ``string.model`` value (and the ``model`` attribute of output files).
    holds_length : bool
        The total length is held by a multiplier: the state carries
        ``sigma, rho, Theta, mu``, shapes start at the wire length, a state
        from a file must have it.
    tabulated_laws : bool
        Takes a strain-tension table (else linear springs only).
    tension_only : bool
        May be tension-only (``string.compression = "slack"`` or ``"tension_only"``).
    """

    name: str
    holds_length: bool
    tabulated_laws: bool
    tension_only: bool


ELASTIC = StringModel("elastic", holds_length=False, tabulated_laws=True, tension_only=True)
REDISTRIBUTION = StringModel("redistribution", holds_length=True, tabulated_laws=False, tension_only=False)

#: the models by name
MODELS = {m.name: m for m in (ELASTIC, REDISTRIBUTION)}


def model_of(case) -> StringModel:
    """The string model of a validated case."""
    return MODELS[case.string.model]
