"""q3's planted bug: impossible evidence is not reset to uniform (0 / 0 gives NaN)."""

from _bugs import BrokenOnReset, Ghost
from independent_solution import *  # noqa: F403
from independent_solution import ExactInference as _Exact


class ExactInference(BrokenOnReset, Ghost):
    def make_inner(self):
        return _Exact()
