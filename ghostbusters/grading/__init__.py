"""The autograder: ``ghostbusters grade`` and ``ghostbusters starter``.

- :mod:`~ghostbusters.grading.cases` -- the TOML test cases shipped in ``cases/``.
- :mod:`~ghostbusters.grading.runner` -- the student's code in a separate, time-limited process.
- :mod:`~ghostbusters.grading.grader` -- questions, reference-vs-student runs, comparisons.
- :mod:`~ghostbusters.grading.report` -- the terminal report and Gradescope's results.json.
- :mod:`~ghostbusters.grading.starter` -- the student template.
"""

from ghostbusters.grading.grader import GradeReport, grade

__all__ = ["GradeReport", "grade"]
