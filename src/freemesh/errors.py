"""The errors FreeMesh raises on purpose, in two families that decide the exit status.

* :class:`InputError` (a ``ValueError``): what the user gave cannot be used — a domain, a mesh
  file, a policy file, a parameter. The command line prints its one-line message after
  ``error:`` and exits with status 2, writing no file.
* :class:`ProcessingError` (a ``RuntimeError``): valid input that a step could not finish —
  meshing, a Gmsh baseline. Exit status 1, one ``error:`` line.

Every message is one line naming the problem and where. Anything else is a bug: the command
line reports it as an internal error in one line, or with its traceback when the environment
variable ``FREEMESH_DEBUG`` is ``1``. Text that came from a file (a name, a path) is shown
through :func:`printable`, so a terminal control code in it is escaped, not obeyed.
"""

from __future__ import annotations

#: Exit status for bad input (CONTRACTS.md).
EXIT_BAD_INPUT = 2
#: Exit status for valid input that could not be processed, and for internal errors.
EXIT_FAILED = 1


class FreeMeshError(Exception):
    """Base of the errors below; the message is one line."""


class InputError(FreeMeshError, ValueError):
    """Input that cannot be used (exit status 2)."""


class ProcessingError(FreeMeshError, RuntimeError):
    """Valid input that a step could not finish (exit status 1)."""


class DomainError(InputError):
    """A domain that cannot be meshed; the message names the problem and where."""


class MeshFormatError(InputError):
    """A mesh file that cannot be read or written."""


class PolicyError(InputError):
    """A policy file that cannot be used."""


class ConfigError(InputError):
    """Pipeline parameters that do not fit the schema; the message names the key."""


class MeshingError(ProcessingError):
    """Meshing stopped without filling the domain; the message says why.

    ``partial`` is the mesh of the quads made before it stopped (or None), which
    self-evolution can still learn from.
    """

    def __init__(self, message: str, partial=None) -> None:
        super().__init__(message)
        self.partial = partial


class BaselineError(ProcessingError):
    """Gmsh failed to mesh a domain."""


def exit_status(exc: BaseException) -> int:
    """The command line's exit status for an error."""
    return EXIT_BAD_INPUT if isinstance(exc, InputError) else EXIT_FAILED


def printable(text: str) -> str:
    """``text`` with every control character (C0, DEL, C1, and the Unicode line and paragraph
    separators) written as a Python escape (``\\x1b``, ``\\n``): safe to print on a terminal
    and always one line."""
    return "".join(_escaped(c) for c in text)


def _escaped(c: str) -> str:
    o = ord(c)
    if o < 0x20 or 0x7F <= o < 0xA0 or o in (0x2028, 0x2029):
        return c.encode("unicode_escape").decode("ascii")
    return c


def one_line(exc: BaseException, empty: str = "") -> str:
    """A library's exception as one short line (its text folded, at most 200 characters);
    ``empty`` (or the exception's type) when it says nothing."""
    text = printable(" ".join(str(exc).split())) or empty or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + "..."
