"""The autograder: ``ghostbusters grade`` and ``ghostbusters starter``.

- :mod:`~ghostbusters.grading.cases` -- the questions, one TOML file each (shipped in ``cases/``;
  more with ``grade --add-cases DIR``).
- :mod:`~ghostbusters.grading.runner` -- the student's code in a separate, time-limited process.
- :mod:`~ghostbusters.grading.grader` -- questions, reference-vs-student runs, comparisons.
- :mod:`~ghostbusters.grading.report` -- the terminal report and Gradescope's results.json.
- :mod:`~ghostbusters.grading.starter` -- the student template.
"""

from ghostbusters.grading.grader import GradeReport, grade

__all__ = ["GradeReport", "grade"]
