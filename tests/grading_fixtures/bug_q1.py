"""q1's planted bug: observe() starts from the belief of the last elapse, so readings that
arrive without an elapse between them forget each other (a real game hides this)."""

from _bugs import ForgetfulObserve, Ghost
from independent_solution import *  # noqa: F403
from independent_solution import ExactInference as _Exact


class ExactInference(ForgetfulObserve, Ghost):
    def make_inner(self):
        return _Exact()
