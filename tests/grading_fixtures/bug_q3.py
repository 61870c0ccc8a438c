"""q3's planted bug: impossible evidence is not reset to uniform (0 / 0 gives NaN)."""

from _bugs import BrokenOnReset, Ghost
from reference_solution import *  # noqa: F403
from reference_solution import ExactInference as _Exact


class ExactInference(BrokenOnReset, Ghost):
    def make_inner(self):
        return _Exact()
