"""Command-line options generated from the frozen parameter dataclasses.

Every field of a parameter dataclass becomes an option ``--prefix-field-name``
(underscores -> dashes) with the dataclass default (the paper's Table 1) and
a help text taken from the field's ``metadata['help']`` or from the class
docstring line that starts with the field name.  Scripts never read
``sys.argv`` at import time: they call the ``add_*`` functions and the
``*_from_args`` builders inside ``main(argv)``.

The run options every script shares (:func:`add_run_options`,
:func:`config_from_args`): ``--shear-rate``, ``--density`` (RunConfig; ``--flow``
only where a run can use another flow than the simple shear), ``--colloid-*`` (ColloidParams: Hamaker constant, radius, z0, E,
nu, springs, van der Waals cutoff and retardation, viscosity), ``--hydro-*``
(HydroModel: SD level, lubrication, cutoffs, minimum gap), ``--step-*``
(StepControl: scheme, dt, tolerance).  The encounter's start plane and stop
criteria: :func:`add_stop_options` (StopCriteria) and ``only=("upstream",)`` of
StartPlacement.
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import re
import sys
from typing import Callable, Optional, Sequence, Type

from .errors import InputError, StepError

__all__ = ["InputError", "add_dataclass_options", "dataclass_from_args", "str2bool", "add_run_options",
           "config_from_args", "add_stop_options", "stop_from_args", "parse_quat", "yade_argv",
           "input_errors", "run_script", "script_main", "add_vtk_options", "vtk_from_args"]


@contextlib.contextmanager
def input_errors(prefix: str = ""):
    """Turn the ValueError/TypeError of validation code (dataclass checks, aggregate files) into
    :class:`InputError` (message prefixed by ``prefix``).  Wrap only the validation of a script's
    inputs, never the simulation: an error there is a failure, not bad input."""
    try:
        yield
    except InputError:
        raise
    except (ValueError, TypeError) as exc:
        raise InputError(f"{prefix}{exc}") from None


def run_script(prog: str, body: Callable[[Optional[list]], int], argv=None) -> int:
    """Run a script's ``body(argv)``: the exit status of every script in ``yade_scripts/``.

    :class:`InputError` (bad input, detected before any work; and its :class:`OutputError`, an
    output that cannot be written, saying where the result is kept): one line ``prog: error: ...``
    on stderr, status 2 (argparse's own errors also exit 2); a :class:`StepError` (a step the
    controller cannot take at the asked tolerance, e.g. ``--step-tol`` below what double
    precision resolves): one line, status 2; Ctrl-C: one line, status 130.
    """
    try:
        return body(argv)
    except InputError as exc:
        print(f"{prog}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except StepError as exc:
        print(f"{prog}: error: the run cannot go on: {' '.join(str(exc).split())} (a looser --step-tol?)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130


def script_main(module_name: str, prog: str, body: Callable[[Optional[list]], int]) -> Callable[..., int]:
    """The entry point of a script in ``yade_scripts/``: returns ``main(argv=None)`` (``body`` under
    :func:`run_script`), and runs it and exits with its status when ``module_name`` is
    ``"__main__"``.  A script's last line: ``main = script_main(__name__, "prog.py", _main)``."""
    def main(argv=None) -> int:
        return run_script(prog, body, argv)
    main.__doc__ = f"Run {prog} with ``argv`` (None: the command line); returns its exit status."
    if module_name == "__main__":
        sys.exit(main())
    return main


def str2bool(v: str) -> bool:
    t = str(v).strip().lower()
    if t in ("1", "true", "yes", "on"):
        return True
    if t in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected a boolean (true/false), got {v!r}")


def _float_or_none(words=("none", "null", "off", "inf")):
    """float, or None for one of ``words`` (a field's ``metadata["none_words"]``)."""
    def parse(v: str):
        return None if str(v).strip().lower() in words else float(v)
    return parse


def _field_help(cls, name: str) -> str:
    doc = cls.__doc__ or ""
    for line in doc.splitlines():
        m = re.match(rf"\s*{re.escape(name)}\s*[:=]\s*(.*)", line)
        if m:
            return m.group(1).strip()
    return ""


def _option_type(tp: str, metadata):
    if "bool" in tp:
        return str2bool
    if "Optional[float]" in tp or "float | None" in tp or ("None" in tp and "float" in tp):
        return _float_or_none(*([metadata["none_words"]] if "none_words" in metadata else []))
    if "float" in tp:
        return float
    if "int" in tp:
        return int
    if "tuple" in tp:
        return _float_tuple
    return str


def _float_tuple(v: str) -> tuple:
    try:
        return tuple(float(t) for t in str(v).split(",") if t.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a comma list of numbers, got {v!r}") from None


def add_dataclass_options(parser: argparse.ArgumentParser, cls: Type, prefix: str = "",
                          skip: Sequence[str] = (), only: Optional[Sequence[str]] = None,
                          group=None, defaults: Optional[dict] = None) -> None:
    """Add one option per field of dataclass ``cls`` (defaults from the dataclass).

    skip: fields left out; only: the fields to add (None: all); group: an argument group to add
    them to (default: a new group named after the class); defaults: command-line defaults that
    differ from the dataclass's (field name -> value).  A field's metadata may set
    ``choices``, ``option`` (the option's name, without prefix and dashes), ``none_words``
    (words meaning None for an optional float) and ``argparse`` (extra ``add_argument``
    keywords, e.g. ``action="store_true"`` for a flag).  The fields added are recorded in the
    parser's defaults, so :func:`dataclass_from_args` reads exactly those.
    """
    if group is None:
        group = parser.add_argument_group(f"{cls.__name__} ({cls.__module__})")
    added = []
    for f in dataclasses.fields(cls):
        if f.name in skip or not f.init or (only is not None and f.name not in only):
            continue
        default = f.default if f.default is not dataclasses.MISSING else (
            f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
        if defaults and f.name in defaults:
            default = defaults[f.name]
        name = f.metadata.get("option", f.name.replace("_", "-"))
        opt = "--" + (prefix + "-" if prefix else "") + name
        helptext = f.metadata.get("help") or _field_help(cls, f.name)
        tp = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
        choices = f.metadata.get("choices")
        kwargs = dict(default=default, dest=_dest(prefix, f.name), type=_option_type(tp, f.metadata),
                      metavar="{" + ",".join(choices) + "}" if choices else f.name.upper(),
                      choices=tuple(choices) if choices else None,
                      help=f"{helptext} (default: {default!r})".replace("%", "%%"))
        extra = dict(f.metadata.get("argparse", {}))
        if "action" in extra:
            for k in ("type", "metavar", "choices"):
                kwargs.pop(k)
        kwargs.update(extra)
        group.add_argument(opt, **kwargs)
        added.append(f.name)
    key = _registry(cls, prefix)
    parser.set_defaults(**{key: tuple(parser.get_default(key) or ()) + tuple(added)})


def _dest(prefix: str, name: str) -> str:
    return f"{prefix}__{name}"


def _registry(cls: Type, prefix: str) -> str:
    return f"__fields__{cls.__module__}.{cls.__qualname__}__{prefix}"


def dataclass_from_args(cls: Type, args: argparse.Namespace, prefix: str = "", **overrides):
    """Build ``cls`` from the options :func:`add_dataclass_options` added for it (and ``overrides``);
    validation runs.  Fields not on the command line keep the dataclass defaults."""
    values = {name: getattr(args, _dest(prefix, name)) for name in getattr(args, _registry(cls, prefix), ())}
    values.update(overrides)
    return cls(**values)


_NESTED = (("colloids", "colloid"), ("hydro", "hydro"), ("control", "step"))


def add_run_options(p: argparse.ArgumentParser, flow: bool = False) -> None:
    """Every physical parameter and model choice of a run (engines.config.RunConfig), Table 1 defaults.

    flow: offer ``--flow`` (the background flow by name); off for runs that exist only in the
    paper's simple shear (encounters, collision maps, aggregate libraries).
    """
    from .colloids import ColloidParams
    from .config import RunConfig
    from .dynamics import StepControl
    from .hydrodynamics import HydroModel

    add_dataclass_options(p, RunConfig, skip=tuple(n for n, _ in _NESTED) + (() if flow else ("flow_name",)))
    for cls, prefix in ((ColloidParams, "colloid"), (HydroModel, "hydro"), (StepControl, "step")):
        add_dataclass_options(p, cls, prefix=prefix)


def config_from_args(args: argparse.Namespace):
    """The RunConfig of the options added by :func:`add_run_options` (validation runs)."""
    from .colloids import ColloidParams
    from .config import RunConfig
    from .dynamics import StepControl
    from .hydrodynamics import HydroModel

    return dataclass_from_args(RunConfig, args,
                               colloids=dataclass_from_args(ColloidParams, args, prefix="colloid"),
                               hydro=dataclass_from_args(HydroModel, args, prefix="hydro"),
                               control=dataclass_from_args(StepControl, args, prefix="step"))


def add_stop_options(p, group=None) -> None:
    """The encounter's stop criteria (engines.encounter.StopCriteria) and its start plane (``--upstream``)."""
    from .encounter import StartPlacement, StopCriteria

    if group is None:
        group = p.add_argument_group("encounter start plane and stop criteria (engines.encounter)")
    add_dataclass_options(p, StartPlacement, only=("upstream",), group=group)
    add_dataclass_options(p, StopCriteria, group=group)


def stop_from_args(args: argparse.Namespace):
    """(upstream, StopCriteria) of the options added by :func:`add_stop_options`."""
    from .encounter import StopCriteria

    return getattr(args, _dest("", "upstream")), dataclass_from_args(StopCriteria, args)


def add_vtk_options(p) -> None:
    """``--vtk DIR`` and ``--vtk-every N``: VTK frames of the run for ParaView (engines.yade.vtk)."""
    g = p.add_argument_group("VTK output for ParaView (YADE's VTKRecorder convention: engines.yade.vtk)")
    g.add_argument("--vtk", default=None, metavar="DIR",
                   help="write DIR/frame-spheres.<iter>.vtu (radii, id, clumpId) and the time index DIR/frame.pvd")
    g.add_argument("--vtk-every", type=int, default=1, metavar="N", help="a frame every N steps (and the last)")


def vtk_from_args(args: argparse.Namespace):
    """(folder, every) of :func:`add_vtk_options`, or None without ``--vtk``; InputError for a bad
    ``--vtk-every`` or a folder that cannot be written."""
    from .outputs import check_writable

    if args.vtk is None:
        if args.vtk_every != 1:
            raise InputError("--vtk-every needs --vtk DIR")
        return None
    if args.vtk_every < 1:
        raise InputError(f"--vtk-every must be >= 1, got {args.vtk_every}")
    check_writable(args.vtk, "--vtk", folder=True)
    return args.vtk, args.vtk_every


def parse_quat(text: str, name: str = "quaternion") -> tuple:
    """A quaternion 'x,y,z,w' from the command line (InputError if it is not 4 numbers)."""
    try:
        q = tuple(float(v) for v in str(text).split(","))
    except ValueError:
        q = ()
    if len(q) != 4:
        raise InputError(f"{name} needs 4 numbers x,y,z,w, got {text!r}")
    if not all(math.isfinite(v) for v in q) or math.sqrt(sum(v * v for v in q)) < 1e-12:
        raise InputError(f"{name} must be a finite, non-zero quaternion x,y,z,w, got {text!r}")
    return q


def yade_argv(argv=None) -> list:
    """Arguments meant for the script, under ``yade -n -x script.py args`` or plain python."""
    if argv is not None:
        return list(argv)
    return list(sys.argv[1:])
