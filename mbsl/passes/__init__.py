"""The passes, in the one list that fixes their order.

Each pass is a function System -> System in its own module (``lower`` takes
the syntax tree). The order is constrained as follows:

- ``lower`` first: it builds the IR and checks every name and expression;
- ``angles`` before ``limits``: an angle limit's definition uses the same
  polynomial rewrite, and the spec puts the circles before the limits;
- ``limits`` before ``simplify``: simplify substitutes the definitions the
  limits create;
- ``simplify`` before ``rank``: the Jacobian is taken of the reduced system;
- ``rank`` after them: it needs the final Φ;
- ``sections`` last: a section cuts the singularity set, so it comes after
  the rank conditions and is never differentiated (mechanisms spec, section 4).

With ``--faces``, ``faces`` takes the system where ``limits`` would (its limits
not yet equations) and splits it into one system per set of limits at a bound;
each goes through the passes after ``limits``, and the whole system, compiled
as without the option, carries them (``System.faces``).

Target-specific passes (the cuik target's split of single monomials) run
after these, from the target registry.
"""

from __future__ import annotations

from typing import Callable

from ..ir import System
from . import angles, faces, limits, lower, rank, sections, simplify
from .lower import Options

PIPELINE: list[tuple[str, Callable[[System], System], Callable[[Options], bool]]] = [
    ("angles", angles.run, lambda o: True),
    ("limits", limits.run, lambda o: True),
    ("simplify", simplify.run, lambda o: o.simplify),
    ("rank", rank.run, lambda o: True),
    ("sections", sections.run, lambda o: True),
]


def run_pipeline(program, options: Options = Options()) -> System:
    return apply_pipeline(lower.run(program, options), options)


def apply_pipeline(system: System, options: Options = Options()) -> System:
    """The passes after ``lower``, for every front end."""
    family = ()
    for k, (name, fn, enabled) in enumerate(PIPELINE):
        if name == "limits" and options.faces:
            family = tuple(_rest(face.system, PIPELINE[k + 1:], options)
                           for face in faces.split(system))
        if enabled(options):
            system = fn(system)
    return system.replace(faces=family) if family else system


def _rest(system: System, passes, options: Options) -> System:
    for _name, fn, enabled in passes:
        if enabled(options):
            system = fn(system)
    return system
