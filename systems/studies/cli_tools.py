"""The pieces every `ptes` command shares: NAME=VALUE parsing, the progress bar, the checks
of input and output paths, and the error handling of ``main`` (ptes.cli puts the commands
together).

Invalid input (a ValueError from the validation, a missing or unreadable input file from
``check_input_path``) exits with status 2 and one ``ptes: error:`` line, without a
traceback; an OSError while running or writing exits with status 1; a run that diverged
(blocks.engine.divergence.DivergenceError) exits with status 3 and one line naming the time
and the block; a run that ended outside its settling band (``settle_status``) exits with
status 4. Warnings are printed as one ``ptes: warning:`` line each.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path


# --- --set NAME=VALUE ---------------------------------------------------------------
def parse_value(text: str, name: str, option: str = "--set", strings: bool = False):
    """'0.5' -> 0.5; '-2,-2,-2,-4' -> [-2.0, -2.0, -2.0, -4.0] (row-major for matrices);
    a word -> the word when ``strings`` (a string parameter), else an error naming it."""
    parts = [s.strip() for s in text.split(",")]
    try:
        vals = [float(s) for s in parts]
    except ValueError:
        if strings and len(parts) == 1:
            return parts[0]
        raise ValueError(f"{option} {name}={text}: {text!r} is not a number or a comma-separated "
                         "list of numbers") from None
    return vals[0] if len(vals) == 1 else vals


def parse_assignments(items, option: str = "--set", qualified: bool = False,
                      strings=()) -> dict:
    """[NAME=VALUE, ...] -> {NAME: value}, each NAME once.

    qualified: names read INSTANCE.NAME (co-simulation) and take one number or a word each.
    strings: names whose values are words (declared string parameters).
    """
    form = "INSTANCE.NAME=VALUE" if qualified else "NAME=VALUE"
    example = "ctrl.input_mode=hold or plant.D=4" if qualified else "T_star=45 or H_star=-2,-2,-2,-4"
    out = {}
    for item in items or []:
        name, eq, value = item.partition("=")
        name = name.strip()
        if not eq or not name or not value.strip() or (qualified and "." not in name):
            raise ValueError(f"{option} {item!r} must read {form} (for example {option} {example})")
        if name in out:
            raise ValueError(f"{option} {name} is given twice")
        v = parse_value(value, name, option, strings=qualified or name in strings)
        if qualified and isinstance(v, list):
            raise ValueError(f"{option} {item!r}: one number per FMU variable (vector entries are "
                             "variables of their own, e.g. ctrl.theta0[1]=-1)")
        out[name] = v
    return out


# --- progress -----------------------------------------------------------------------
class Progress:
    """A one-line progress bar on stderr, redrawn at most 10 times a second.

    ``bar(t, t_end)`` for a run over [t0, t_end] (t0 = 0 unless given); with ``unit``
    (e.g. "runs") it counts items instead: ``bar(done, total)`` shows "done/total runs"."""

    def __init__(self, label: str, width: int = 30, t0: float = 0.0, unit: str | None = None):
        self.label, self.width, self.t0, self.unit = label, width, t0, unit
        self.start = time.perf_counter()
        self.last = -1.0

    def __call__(self, t: float, t_end: float):
        now = time.perf_counter()
        if now - self.last < 0.1 and t < t_end:
            return
        self.last = now
        span = t_end - self.t0
        frac = min(max((t - self.t0) / span, 0.0), 1.0) if span > 0 else 1.0
        done = int(round(frac * self.width))
        elapsed = now - self.start
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        where = f"{t:.0f}/{t_end:.0f} {self.unit}" if self.unit else f"t = {t:.4g}/{t_end:.4g} s"
        sys.stderr.write(f"\r{self.label} [{'#' * done}{'-' * (self.width - done)}] "
                         f"{100 * frac:5.1f}%  {where}  eta {eta:4.0f} s ")
        sys.stderr.flush()

    def close(self):
        sys.stderr.write("\n")
        sys.stderr.flush()


def progress_wanted(quiet: bool) -> bool:
    """A bar only for a person watching: not --quiet, and stderr is a terminal."""
    return not quiet and sys.stderr.isatty()


def progress_bar(label: str, quiet: bool, t0: float = 0.0, unit: str | None = None) -> Progress | None:
    return Progress(label, t0=t0, unit=unit) if progress_wanted(quiet) else None


# --- output paths ---------------------------------------------------------------------
def check_output_path(option: str, path) -> None:
    """Fail before any work when an output file could not be written (names the option)."""
    if not path or str(path) == "-":
        return
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise ValueError(f"{option} {path}: is a folder, not a file name")
    if not folder.is_dir():
        raise ValueError(f"{option} {path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise ValueError(f"{option} {path}: the folder {folder} is not writable")


def write_diverged(exc, out, plot) -> None:
    """The CSV and PNG of the records up to a divergence (exc: a DivergenceError)."""
    if exc.result is not None and out and str(out) != "-":
        write_outputs(exc.result, out, plot, quiet=True)
        exc.saved_to = str(out)


def check_input_path(option: str, path, exc: type = ValueError) -> Path:
    """An input file that exists and can be opened, else ``exc`` naming the option and path."""
    if path is None or not str(path):
        raise exc(f"{option}: give a file name")
    path = Path(path)
    if not path.exists():
        raise exc(f"{option} {path}: no such file")
    if path.is_dir():
        raise exc(f"{option} {path}: is a folder, not a file")
    try:
        with open(path, "rb"):
            pass
    except OSError as err:
        raise exc(f"{option} {path}: cannot be read ({err.strerror or err})") from None
    return path


def settle_status(res, command: str) -> int:
    """0, or MISSED_EXIT with one stderr line (also with --quiet) when the run ended outside
    its settling band (meta["settle_check"], systems.studies.settling)."""
    from systems.studies.settling import MISSED_EXIT

    check = res.meta.get("settle_check") or {}
    if check.get("status") != "missed":
        return 0
    print(f"ptes {command}: prescribed times {check['text']}", file=sys.stderr)
    return MISSED_EXIT


def write_outputs(res, out, plot, quiet: bool) -> None:
    """The CSV and PNG of a result, and its summary (not with --quiet or a CSV on stdout)."""
    if out:
        res.to_csv(out)
    if plot:
        res.plot(plot)
    if not quiet and out != "-":
        print(res.summary())


# --- main -------------------------------------------------------------------------------
def join_negative_values(argv: list) -> list:
    """``--dt -1e-4`` -> ``--dt=-1e-4``: argparse would take -1e-4 for an option and report a
    missing value instead of letting the validation name the bad number."""
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        if a.startswith("--") and "=" not in a and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            try:
                float(argv[i + 1])
            except ValueError:
                pass
            else:
                out.append(f"{a}={argv[i + 1]}")
                i += 2
                continue
        out.append(a)
        i += 1
    return out


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"ptes: warning: {message}", file=sys.stderr if file is None else file)


def run(ap: argparse.ArgumentParser, argv=None, errors: tuple = ()) -> int:
    """Parse ``argv`` and call the chosen command's ``func(args)``; map errors to exit codes
    (DivergenceError: 3; ValueError and the types in ``errors``: 2; OSError: 1)."""
    args = ap.parse_args(join_negative_values(list(sys.argv[1:] if argv is None else argv)))
    func = getattr(args, "func", None)
    if func is None:
        ap.print_help()
        return 0
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        return _call(func, args, errors)


def _call(func, args, errors: tuple) -> int:
    from blocks.engine.divergence import DivergenceError

    try:
        return int(func(args) or 0)
    except DivergenceError as exc:           # the run diverged: the records up to then are kept
        saved = f" (the records up to then are in {exc.saved_to})" if exc.saved_to else ""
        print(f"ptes: {exc}{saved}", file=sys.stderr)
        return 3
    except (ValueError, *errors) as exc:     # validation errors (DiagramError is a ValueError)
        text = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc   # unquoted
        print(f"ptes: error: {text}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"ptes: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("ptes: interrupted", file=sys.stderr)
        return 130
