"""How consecutive phases join (thesis §2.2.3, §3.1): the zero-duration transition stages.

* :class:`Continuous`: positions and velocities continue.
* :class:`Impact`: positions continue; velocities jump by the impact map (2.27) onto the
  contacts of the next phase, with restitution ``e``: the normal velocity of a newly gained
  contact after impact is ``-e`` times the one before, contacts kept from before stay at rest,
  and the impulses are decision variables available in the solution.
* :class:`FreeJump`: positions, velocities and controls may jump (stacked scenarios of a
  design problem, where each scenario is a different subject).
"""

from __future__ import annotations

from dataclasses import dataclass

from humoc.errors import InputError


@dataclass(frozen=True)
class Continuous:
    pass


@dataclass(frozen=True)
class Impact:
    """Rigid impact with restitution ``restitution`` in [0, 1].

    ``contacts`` are the contacts the impact map (2.27) acts on: by default those of the next
    phase (a contact gain); give them explicitly for a bounce, where the next phase is a flight.
    Axes without a contact keep their momentum. ``impulse_weight`` > 0 adds
    ``impulse_weight * |Lambda|^2`` to the objective (objective ``impulse/<before>-><after>``).
    """

    restitution: float = 0.0
    contacts: tuple = ()
    #: weight of the squared impulses in the objective, per (N s)^2 (0: not charged)
    impulse_weight: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "contacts", tuple(self.contacts))
        if not 0.0 <= self.restitution <= 1.0:
            raise InputError("restitution", f"must lie in [0, 1], got {self.restitution!r}")
        if not self.impulse_weight >= 0.0:
            raise InputError("impulse_weight", f"must be >= 0, got {self.impulse_weight!r}")


@dataclass(frozen=True)
class FreeJump:
    pass


Transition = Continuous | Impact | FreeJump
