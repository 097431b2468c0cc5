"""The command line's one error boundary (docs/errors.md).

Every command runs inside :meth:`Boundary.invoke`. ethobt's own typed errors
(:class:`ethobt.base.errors.EthobtError`) become one line on stderr and their documented exit
status, and so do the conditions of the machine (no memory, an OS refusal). Anything else is a
bug: a line saying so, the traceback, and :data:`ethobt.base.errors.EXIT_BUG`. Usage errors of
the option parser and ``typer.Exit`` pass through.
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

import typer
from typer.core import TyperGroup

from ethobt.base import errors as codes
from ethobt.base.errors import (
    EthobtError,
    LimitExceeded,
    NonFiniteValue,
    PathError,
    TaskFileError,
)
from ethobt.cli.interrupt import EXIT_TERMINATED, Terminated, while_running
from ethobt.dsl.loading import TaskValidationError

BUG = "ethobt: internal error (a bug in ethobt or a plug-in; please report it with the traceback)"


class CommandError(EthobtError):
    """What a command refuses (:func:`fail`): a one-line message and its exit status."""

    def __init__(self, message: str, exit_code: int = codes.EXIT_BAD_INPUT) -> None:
        super().__init__(message)
        self.exit_code = exit_code


#: Errors whose message already says where they come from: :func:`about` leaves them be.
_PLACED = (
    CommandError,
    TaskFileError,
    TaskValidationError,
    PathError,
    NonFiniteValue,
    LimitExceeded,
)


def fail(message: str, code: int = codes.EXIT_BAD_INPUT) -> NoReturn:
    """Stop the command with a one-line error (never a traceback) and exit status ``code``."""
    raise CommandError(message, code)


def refuse_unused(ctx: typer.Context, unused: dict[str, str]) -> None:
    """No silent ignores: an option given on the command line that does not apply (the
    parameter names of ``unused``, each with what it needs) is an error, exit 2."""
    from typer._click.core import ParameterSource

    for param, needs in unused.items():
        if ctx.get_parameter_source(param) is ParameterSource.COMMANDLINE:
            fail(f"--{param.replace('_', '-')} {needs}")


@contextmanager
def about(path: Path) -> Iterator[None]:
    """Prefix the typed errors raised inside with the file they are about (``FILE: ...``),
    unless they name their place themselves (a positioned task error, a path error)."""
    try:
        yield
    except _PLACED:
        raise
    except EthobtError as err:
        raise CommandError(f"{path}: {err}", err.exit_code) from err


def say(message: str) -> None:
    """A message on stderr, as it is (a task's positioned errors: one line each)."""
    try:
        sys.stderr.write(message + "\n")
        sys.stderr.flush()
    except (OSError, ValueError):
        pass


class Boundary(TyperGroup):
    """A command group whose commands all run inside the one error boundary."""

    def invoke(self, ctx: Any) -> Any:
        while_running()
        try:
            return super().invoke(ctx)
        except (typer.Exit, typer.Abort, typer.TyperException):
            raise  # typer's own: an exit status, or a usage error it prints itself
        except Terminated:
            code, line = EXIT_TERMINATED, "terminated"
        except KeyboardInterrupt:
            code, line = codes.EXIT_INTERRUPTED, "interrupted"
        except TaskValidationError as err:  # one positioned line per error
            for each in err.errors:
                say(str(each))
            ctx.exit(err.exit_code)
        except EthobtError as err:
            code, line = err.exit_code, str(err)
        except MemoryError:
            code = codes.EXIT_RESOURCES
            line = "ethobt: out of memory; try smaller sizes (--steps, --hidden, --networks)"
        except RecursionError:
            code, line = codes.EXIT_RESOURCES, "ethobt: input nested too deeply (recursion limit)"
        except UnicodeDecodeError as err:
            code, line = codes.EXIT_BAD_INPUT, f"ethobt: text is not valid UTF-8: {err}"
        except OSError as err:
            code, line = codes.EXIT_OS, codes.os_error_line(err)
        except Exception as err:
            say(_one_line(f"{BUG}: {type(err).__name__}: {err}"))
            traceback.print_exception(err, file=sys.stderr)
            ctx.exit(codes.EXIT_BUG)
        say(_one_line(line))
        ctx.exit(code)


def _one_line(message: str) -> str:
    """The message on one line, whatever it holds (an OS reason, a bug's message)."""
    return " ".join(message.split("\n"))
