"""The hybrid stage: Ipopt refinement of the swarm's members, and a reference front.

- :mod:`.records`: :class:`Refinement`, :class:`Solution` and the outcome enums.
- :mod:`.nlp`: the NLP of one exchange round on the symbolic spline.
- :mod:`.exchange`: the exchange loop that makes the limits exact and the clearance certified.
- :mod:`.refiner`: :class:`Refiner`, one member refined and kept only if it is better.
- :mod:`.front`: :func:`refine_front`, the member solves, anchors and gap fillers as jobs.
- :mod:`.starts` and :mod:`.reference`: starting points, :func:`reference_front`.
"""

from .front import AnchorJob, Job, MemberJob, RunJobs, refine_front, run_job, run_serially
from .records import Refinement, RefineReason, Solution, SolveKind, SolveOutcome
from .reference import ReferenceFront, reference_front
from .refiner import Refiner
from .starts import travel_start

__all__ = [
    "AnchorJob",
    "Job",
    "MemberJob",
    "ReferenceFront",
    "RefineReason",
    "Refinement",
    "Refiner",
    "RunJobs",
    "Solution",
    "SolveKind",
    "SolveOutcome",
    "refine_front",
    "reference_front",
    "run_job",
    "run_serially",
    "travel_start",
]
