"""Exceptions raised by springid.

Every error the command line reports with exit code 2 (bad input) arrives in
Python as a ``ValueError`` subclass; an analysis that could not be carried
out (the solver or the integrator failed) as a ``RuntimeError`` subclass.
"""

from typing import List, NamedTuple, Optional


class Problem(NamedTuple):
    """One problem found in the input: where, and what is wrong.

    ``file`` is the file the problem is in (``<arrays: run>`` for data given
    as arrays), ``line`` the 1-based line of that file when the problem is on
    one line, ``column`` the CSV column or TOML key when known.
    """

    file: str
    line: Optional[int]
    column: Optional[str]
    message: str

    def __str__(self) -> str:
        text = self.file
        if self.line is not None:
            text += f":{self.line}"
        if self.column is not None:
            text += f": column '{self.column}'"
        return f"{text}: {self.message}"


class SpringidError(Exception):
    """Base class of every springid exception."""


class InputError(SpringidError, ValueError):
    """The input or an option is wrong (the CLI's exit code 2).

    ``file`` names the file concerned when there is one, else ``None``.
    """

    file: Optional[str] = None


class DataError(InputError):
    """A dataset, run or array was refused.

    ``problems`` lists every problem found (loading goes on past the first);
    ``file``, ``line``, ``column`` and ``message`` are those of the first.
    """

    problems: List[Problem] = []
    line: Optional[int] = None
    column: Optional[str] = None
    message: str = ""


class ModelError(InputError):
    """An unknown model, switch or parameter name, or a parameter out of range."""


class AnalysisError(SpringidError, RuntimeError):
    """The analysis could not be carried out (solver, integrator or bootstrap failure)."""
