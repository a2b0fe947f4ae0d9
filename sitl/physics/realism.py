"""Which realism effects an emulated vehicle has (all off: the ideal vehicle).

Each effect's parameters live in the profile (``sitl/profiles/*.toml``,
with their sources); this only says which are on. docs/sitl.md has the
table: effect, model, parameters, source, how to turn it off.

=================  ==========================================================
effect             what it adds
=================  ==========================================================
``firmware``       the firmware's tick semantics (crazyflie.md §14b: thrust
                   latched at the attitude rate, rate PIDs reset to a previous
                   measurement of 0, yaw target in float32) and the 2014 angle
                   loop's time step (§14.3)
``thrust``         the firmware's battery-compensated linear thrust with its
                   dead zone (cf21; §9 "Battery compensation")
``battery``        a 1S LiPo: open-circuit voltage against state of charge,
                   internal resistance, capacity, sag under the motors'
                   current; thrust per command falls with it where the
                   firmware does not compensate (cf1-2014)
``drag``           rotor drag, F = -K (sum of rotor speeds) v_body (FÖRSTER)
``rotor-lag``      the motor lag acts on rotor speed (thrust = kf w^2), not on
                   thrust
``ground-effect``  Cheeseman-Bennett: T / T_inf = 1 / (1 - (R / 4 z)^2)
``latency``        a real lab's motion-capture and radio latency, where none
                   is asked for
``estimator``      an onboard attitude estimator (Mahony) fed by a noisy,
                   biased IMU: the controller and the attitude telemetry see
                   the estimate, not the truth
=================  ==========================================================

By default every effect is on (``sitl --realistic``): the vehicle is as
real as the notes allow. ``sitl --ideal`` turns them all off: the vehicle
of before this module, exactly. ``--realism firmware,thrust`` turns on only
those. The environment variable ``SITL_REALISM`` (``ideal``, ``realistic``
or a list) sets the default, so a test tier can be flown on the ideal
vehicle without changing its command lines. (The `Vehicle` class itself
defaults to ideal: unit tests of one effect turn on only that effect.)
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass, fields

EFFECTS = (
    "firmware",
    "thrust",
    "battery",
    "drag",
    "rotor-lag",
    "ground-effect",
    "latency",
    "estimator",
)
"""Effect names, as on the command line."""

ENV_VARIABLE = "SITL_REALISM"
"""Default of ``--realism`` when no flag is given."""


@dataclass(frozen=True)
class Realism:
    """The effects that are on (see the module table); all False is ideal."""

    firmware: bool = False
    thrust: bool = False
    battery: bool = False
    drag: bool = False
    rotor_lag: bool = False
    ground_effect: bool = False
    latency: bool = False
    estimator: bool = False

    @classmethod
    def ideal(cls) -> Realism:
        """Every effect off: the idealised vehicle."""
        return cls()

    @classmethod
    def realistic(cls) -> Realism:
        """Every effect on."""
        return cls(**{f.name: True for f in fields(cls)})

    @classmethod
    def parse(cls, text: str) -> Realism:
        """``ideal``, ``realistic`` (or ``all``), or a comma list of `EFFECTS`.

        Raises:
            ValueError: an unknown word, naming it and the choices.
        """
        words = [w.strip() for w in text.split(",") if w.strip()]
        if words in (["ideal"], ["none"], []):
            return cls.ideal()
        if words in (["realistic"], ["all"]):
            return cls.realistic()
        for w in words:
            if w not in EFFECTS:
                raise ValueError(
                    f"realism effect {w!r}: expected ideal, realistic or a comma "
                    f"list of {', '.join(EFFECTS)}"
                )
        return cls(**{w.replace("-", "_"): True for w in words})

    @property
    def names(self) -> tuple[str, ...]:
        """The effects that are on, as on the command line."""
        return tuple(e for e in EFFECTS if getattr(self, e.replace("-", "_")))

    @property
    def label(self) -> str:
        """``ideal``, ``realistic`` or the comma list."""
        if not self.names:
            return "ideal"
        return "realistic" if len(self.names) == len(EFFECTS) else ",".join(self.names)


def add_realism_arguments(p: argparse.ArgumentParser) -> None:
    """``--ideal``, ``--realistic``, ``--realism LIST``, ``--battery-soc S``."""
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--ideal",
        action="store_true",
        help="no realism effect: the idealised vehicle",
    )
    g.add_argument(
        "--realistic",
        action="store_true",
        help=f"every realism effect on ({', '.join(EFFECTS)}; the default)",
    )
    g.add_argument(
        "--realism",
        metavar="EFFECT,...",
        help="only these effects on (default: $SITL_REALISM, else every one)",
    )
    p.add_argument(
        "--battery-soc",
        type=float,
        metavar="S",
        help="state of charge of the cell at boot, 0 ... 1 (with the battery "
        "effect; default: the profile's, 1.0)",
    )


def realism_from_args(a: argparse.Namespace) -> Realism:
    """The effects asked for by the flags, else by ``SITL_REALISM``, else all."""
    if a.ideal:
        return Realism.ideal()
    if a.realistic:
        return Realism.realistic()
    if a.realism is not None:
        return Realism.parse(a.realism)
    return Realism.parse(os.environ.get(ENV_VARIABLE, "all"))
