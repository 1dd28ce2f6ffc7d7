"""Command line: ``python -m orchestration {run,check,info,list,build,export-ssp,export-osp,export-fmu,sweep}``.

Exit codes: 0 success, 1 simulation failure (also a run over its ``--timeout``), 2 bad input or
usage, 130 interrupted by the user (Ctrl-C; the rows so far are kept). Never a traceback for a
user error: every problem is printed, with the names that were available.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from components import __version__
from orchestration.errors import (EXIT_FAIL, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, RunInterrupted, ScenarioError,
                                  UsageError, closest, counted)
from orchestration import STARTED
from orchestration.files import StdoutError, checked_stdout, say, silence_stdout, supervisor_lock, write_failure
from orchestration.master.kinds import ALGORITHMS
from orchestration.paths import FMU_DIR, PROJECT



from orchestration.cli_args import MAX_SET_NESTING, _parse_maps, _parse_sets, _parse_swaps, _parse_value  # noqa: F401 - tests import them from here


def _swap_first(args) -> tuple[int, Any]:
    """``--swap``: print the interface diff; (exit code, structure) - EXIT_USAGE when unsafe."""
    from orchestration.exchange.swap.report import swap_report

    if args.record:
        raise UsageError("--record does not combine with --swap: list the variables in [output].variables")
    swaps = _parse_swaps(args.swap)
    rep = swap_report(args.scenario, swaps, no_fmi=args.no_fmi, overrides=_parse_sets(args.set),
                      stop=args.stop, algorithm=args.algorithm, strict=args.strict,
                      fmu_path=args.fmu_path or (), maps=_parse_maps(args.map, swaps))
    print(rep.format())
    if not rep.ok:
        n = len(rep.all_problems)
        print(f"error: the swap is not safe: {n} problem{'s' if n != 1 else ''} (listed above)", file=sys.stderr)
        return EXIT_USAGE, None
    return EXIT_OK, rep.structure


def _isolate_swapped(st, args) -> None:
    """``--isolate`` with ``--swap``: the swap report's structure, every FMU in a helper process."""
    if args.isolate:
        from orchestration.master.isolating import isolate_all
        problems = isolate_all(st)
        if problems:
            raise ScenarioError(problems, args.scenario)


def cmd_check(args) -> int:
    from orchestration.master.api import check_scenario, stop_problems
    from orchestration.master.execution import horizon
    from orchestration.sweep import check_sweep_file, is_sweep_file

    if is_sweep_file(args.scenario):  # a sweep file (scenarios/sweeps/): its own checks, `make check` too
        return check_sweep_file(args.scenario)
    if getattr(args, "swap", None):
        code, st = _swap_first(args)
        if code != EXIT_OK:
            return code
        _isolate_swapped(st, args)
    else:
        _map_needs_swap(args)
        st = check_scenario(args.scenario, no_fmi=args.no_fmi, overrides=_parse_sets(args.set), stop=args.stop,
                            algorithm=args.algorithm, strict=args.strict, isolate=args.isolate, record=args.record,
                            fmu_path=args.fmu_path or (), need_stop=False)   # checking needs no stop time
    scen = st.scenario
    if args.stop is not None:   # checked as `run --stop` checks it, so check passes what run accepts
        problems = stop_problems(st, args.stop)
        if problems:
            raise ScenarioError(problems, args.scenario)
    _t_stop, n_steps = horizon(st, args.stop)
    steps = f"{counted(n_steps, 'step')} of {scen.step:g} s" if scen.timed else f"no stop time, step {scen.step:g} s"
    print(f"{args.scenario}: OK ({counted(len(st.components), 'component')}, "
          f"{counted(len(scen.connections), 'connection')}, {steps}, {st.algorithm})")
    order = []
    for ci, kind, _names in st.phase_a:
        nm = st.components[ci].name
        if kind == "get" and nm not in order:
            order.append(nm)
    print("  evaluation order: " + " -> ".join(order))
    _print_found(st)
    if scen.stop_note:
        print(f"  note: {scen.stop_note} (`check` needs none; `run` does)")
    for note in st.notes:
        print(f"  note: {note}")
    return EXIT_OK


def _print_found(st) -> None:
    """``check``: where each FMU file named by a path was found on the search path."""
    found = [(c.name, cs.fmu_path, c.found_in) for cs in st.components
             for c in [st.scenario.components[cs.name]] if c.found_in and cs.fmu_path is not None]
    if found and not st.no_fmi:
        print("  FMUs:")
        for name, path, where in found:
            print(f"    {name}: {path} ({where})")


def _map_needs_swap(args) -> None:
    if getattr(args, "map", None):
        raise UsageError(f"--map {args.map[0]}: expected a --swap COMP=PATH.fmu for the map to apply to "
                         f"(a scenario's own component takes map = {{...}} in its [components.NAME] table)")


def cmd_run(args) -> int:
    from orchestration.files import folder_lock
    from orchestration.master.api import check_scenario, output_dir_problems

    from orchestration.master.owner import clear_other, owner_problem

    scen_path = Path(args.scenario)
    out = _run_out(args)
    if getattr(args, "swap", None):
        code, st = _swap_first(args)   # the same diff as `check --swap`; an unsafe swap never runs
        if code != EXIT_OK:
            return code
        _isolate_swapped(st, args)
    else:
        _map_needs_swap(args)
        st = check_scenario(scen_path, no_fmi=args.no_fmi, overrides=_parse_sets(args.set), stop=args.stop,
                            algorithm=args.algorithm, strict=args.strict, isolate=args.isolate, record=args.record,
                            fmu_path=args.fmu_path or ())
    problems = output_dir_problems(out, "--out" if args.out else "results folder")
    if problems:
        raise ScenarioError(problems, str(scen_path))
    with folder_lock(out):   # the run, its plot and profile: one command per output folder at a time
        # Never silently over another scenario's results (same file name, another folder).
        owned = owner_problem(out, st.scenario.source, "--out" if args.out else "results folder")
        if owned and not args.overwrite:
            raise ScenarioError([owned], str(scen_path))
        if owned:
            clear_other(out, st.scenario.source)
        return _run_checked(args, st, scen_path, out)


def _run_out(args) -> Path:
    """The folder ``run`` writes into: ``--out``, else results/<stem>/ beside the scenario (the
    project's results/ for a scenario inside the project: master/owner.py)."""
    from orchestration.master.owner import default_out

    return Path(args.out) if args.out else default_out(args.scenario)


def _run_checked(args, st, scen_path: Path, out: Path) -> int:
    """``run`` of a checked structure into folder ``out`` (locked), and its report."""
    from orchestration.master.api import run_scenario, run_structure

    swaps = _parse_swaps(getattr(args, "swap", None))
    res = run_structure(st, stop=args.stop, out_dir=out, progress=None if not args.quiet else False,
                        profile=args.profile, timeout=args.timeout, timeout_from=STARTED, log=args.log,
                        formats=args.formats)
    mode = "no-FMI" if args.no_fmi else "FMU"
    if res.profile:
        from orchestration.master.profiling import format_comparison, format_profile, write_profile
        if args.no_fmi and res.ok:
            # --profile --no-fmi: time the FMU run too (results are the no-FMI run's) and show,
            # per block, what the FMI boundary costs: FMU time minus no-FMI time.
            fmu = run_scenario(scen_path, no_fmi=False, stop=args.stop, out_dir=None, overrides=_parse_sets(args.set),
                               progress=False, profile=True, swaps=swaps, algorithm=args.algorithm, strict=args.strict,
                               log=args.log, fmu_path=args.fmu_path or (), maps=_parse_maps(args.map, swaps))
            if not fmu.ok:
                print(format_profile(res.profile, "no-FMI run, microseconds per base step"))
                print(f"error: the FMU run for the comparison failed: {fmu.error}", file=sys.stderr)
                return EXIT_FAIL
            print(format_comparison(fmu.profile, res.profile))
            print(f"  FMU run's loop: {fmu.loop_text}")
            print(f"  profile: {write_profile(fmu.profile, out / 'profile.csv', nofmi=res.profile)}")
        else:
            print(format_profile(res.profile, f"{mode} run, microseconds per base step"))
            print(f"  loop: {res.loop_text}")
            print(f"  profile: {write_profile(res.profile, out / 'profile.csv')}")
    plot = None
    # Named as the CSV beside it: a folder's scenario file (OspSystemStructure.xml, an .ssd)
    png = out / f"{res.structure.scenario.source.stem}.png"
    if not args.no_plot and res.table.shape[0] >= 1:   # a failed run's rows too, even its first one alone
        try:
            from orchestration.reports.plots import plot_result
            ports = res.structure.scenario.plot if scen_path.suffix == ".toml" else None
            plot = plot_result(res, png, ports=ports)
        except Exception as exc:  # noqa: BLE001 - a plot failure must not turn a good run into a failure
            print(f"warning: plot not written: {exc}", file=sys.stderr)
    if plot is None:
        png.unlink(missing_ok=True)   # an earlier run's plot must not stand beside this run's results
    print(f"{scen_path}: {'OK' if res.ok else 'FAILED'} ({mode}) simulated {res.sim_time:g} s in "
          f"{res.wall_time:.2f} s wall (real-time factor {res.real_time_factor:.0f}; "
          f"{res.setup_time:.2f} s of it loading and instantiating)")
    for i, path in enumerate(res.files.values()):
        print(f"  {'results:' if i == 0 else '':<8} {path}")
    if plot:
        print(f"  plot:    {plot}")
    if res.termination_note:
        print(f"note: {res.termination_note}")
    if not res.ok:
        print(f"error: {res.error}", file=sys.stderr)
        first, *others = res.files.values()
        if len(res.time):
            print(f"  results up to t = {res.time[-1]:g} s are on disk, in {first}"
                  + "".join(f"{' and' if p == others[-1] else ','} {p.name}" for p in others)
                  + " (named .partial: the run did not complete)", file=sys.stderr)
        else:
            print(f"  it failed before the first result row (the header is in {first})", file=sys.stderr)
        return res.error.exit_code if isinstance(res.error, RunInterrupted) else EXIT_FAIL
    return EXIT_OK


def cmd_info(args) -> int:
    from orchestration.fmi.describe import DescribeError, read_fmu

    path = Path(args.fmu)
    if not path.suffix and not path.exists():
        path = FMU_DIR / f"{args.fmu}.fmu"
    if not path.exists() and (Path(args.fmu).suffix or "/" in args.fmu):   # a folder is read_fmu's to name
        raise UsageError(f"no such FMU file: {args.fmu}")
    if not path.exists():
        built = sorted(p.stem for p in FMU_DIR.glob("*.fmu"))
        close = closest(path.stem, built)
        hint = f"did you mean {', '.join(close)}? " if close else ""
        listing = f"built: {', '.join(built)}" if built else "none is built: run `make fmus`"
        raise UsageError(f"no such FMU: {args.fmu} ({hint}{listing}; in {FMU_DIR})")
    try:
        itf = read_fmu(path)
    except DescribeError as exc:
        raise UsageError(str(exc)) from None
    print(f"{path.name}: {itf.model_name} (FMI {itf.fmi_version}, {itf.generation_tool or 'unknown tool'})")
    if itf.description:
        print(f"  {itf.description}")
    print(f"  co-simulation: {itf.co_simulation}, model exchange: {itf.model_exchange}, "
          f"state save/restore: {itf.can_get_set_state}, binaries: {', '.join(itf.binaries) or 'none'}")
    for interface in itf.interfaces:
        for reason in itf.problems(interface)[len(itf.unsupported):]:
            print(f"  NOT RUNNABLE HERE as {interface}: {reason}")
    for reason in itf.unsupported:
        print(f"  NOT RUNNABLE HERE: {reason}")
    print(f"  {'variable':<22} {'causality':<11} {'type':<11} {'unit':<7} {'start':<12} description")
    for v in itf.variables.values():
        start = "" if v.start is None else f"{v.start:g}" if isinstance(v.start, float) else str(v.start)
        if isinstance(v.start, list):   # an FMI 3 array's start values, row-major
            start = " ".join(f"{x:g}" if isinstance(x, float) else str(x) for x in v.start)
        if isinstance(v.start, bool):
            start = "true" if v.start else "false"
        # The type as the FMU declares it (FMI 3: Float32, Int16, ...), with its array dimensions.
        tname = (v.fmi_type or v.type) + (f"[{','.join(v.dims)}]" if v.dims else "")
        extra = ""
        if v.causality == "output":
            d = itf.output_deps.get(v.name)
            extra = "  [depends on: all inputs]" if d is None else (f"  [depends on: {', '.join(d)}]" if d else "  [state only]")
        items = itf.items(v)
        if items:
            extra += "  [items: " + ", ".join(f"{k} = {n}" for k, n in items.items()) + "]"
        print(f"  {v.name:<22} {v.causality:<11} {tname:<11} {v.unit:<7} {start:<12} {v.description}{extra}")
    return EXIT_OK


def cmd_list(args) -> int:
    scen_dir = PROJECT / "scenarios"
    print("scenarios:")
    from orchestration.master.scenario import read_toml

    for p in sorted(scen_dir.rglob("*.toml")):
        data = read_toml(p, [])   # with tomli where there is no tomllib (Python 3.10)
        title = data.get("title", "") if isinstance(data, dict) else ""
        print(f"  {p.relative_to(PROJECT)}" + (f"  - {title}" if title else ""))
    fmus = sorted(FMU_DIR.glob("*.fmu"))
    print(f"FMUs in {FMU_DIR}:" if fmus else f"FMUs: none built in {FMU_DIR} (run `make fmus`)")
    for p in fmus:
        print(f"  {p.name}")
    return EXIT_OK


def cmd_build(args) -> int:
    from orchestration.build import main as build_main
    return build_main((["--force"] if args.force else []) + args.files)


def cmd_export_ssp(args) -> int:
    from orchestration.formats.ssp_schema import SspError
    from orchestration.exchange.ssp_write import main_export
    from orchestration.master.api import output_dir_problems

    out = Path(args.out)
    if out.is_dir():
        raise UsageError(f"export-ssp {out}: expected the name of the .ssp file to write, but it is a folder")
    problems = output_dir_problems(out.parent, f"export-ssp {out}: its folder")
    if problems:
        raise UsageError(problems[0])
    try:
        main_export(args.scenario, args.out, swaps=_parse_swaps(args.swap), overrides=_parse_sets(args.set),
                    stop=args.stop, version=args.ssp_version, inline_parameters=args.inline_parameters)
    except SspError as exc:
        raise UsageError(str(exc)) from None
    return EXIT_OK


def _names(items: list[str] | None) -> list[str]:
    """``--components a,b --components c`` -> [a, b, c]."""
    return [n.strip() for item in items or [] for n in item.split(",") if n.strip()]


def cmd_export_fmu(args) -> int:
    from orchestration.exchange.fmu_export.export_fmu import export_fmu
    from orchestration.exchange.fmu_export.subsystem_build import ExportBuildError

    try:
        done = export_fmu(args.scenario, args.out, _names(args.components), fmi=args.fmi,
                          overrides=_parse_sets(args.set), outputs=_names(args.output),
                          parameters=_names(args.parameters), write=args.write_scenario, allow_lag=args.allow_lag,
                          container=args.container)
    except ExportBuildError as exc:
        raise UsageError(str(exc)) from None
    sub = done.subsystem
    kind = "this project's master in a PythonFMU FMU" if sub.container == "master" else "FMPy's Container FMU"
    print(f"{done.fmu}: FMI {args.fmi}.0 co-simulation FMU ({kind}) of {', '.join(sub.members)} "
          f"({counted(len(sub.inputs), 'input')}, {counted(len(sub.outputs), 'output')}, "
          f"{counted(len(sub.parameters), 'parameter')}, {counted(len(sub.links), 'inner connection')}, "
          f"step {sub.step:g} s)")
    if sub.chosen_because:
        print(f"  --container auto chose the master: {sub.chosen_because}")
    for lag in sub.lagged:
        print(f"  note (--allow-lag): {lag}")
    if done.scenario is not None:
        print(f"  scenario: {done.scenario}")
    return EXIT_OK


def cmd_sweep(args) -> int:
    from orchestration.sweep import cmd_sweep as sweep_main
    return sweep_main(args)


EXIT_CODES_HELP = (f"exit codes: {EXIT_OK} success, {EXIT_FAIL} simulation failure (also over --timeout), "
                   f"{EXIT_USAGE} bad input or usage, {EXIT_INTERRUPTED} interrupted by the user (Ctrl-C; "
                   f"the rows so far are kept)")


def _add_export_fmu(sub) -> None:
    p = sub.add_parser("export-fmu", help="export some components of a scenario, and the connections among them, "
                                          "as one co-simulation FMU (FMPy's Container FMU, or our master inside)")
    p.add_argument("scenario")
    p.add_argument("out", help="the .fmu file to write")
    p.add_argument("--components", action="append", required=True, metavar="A,B,C",
                   help="the members of the subsystem (comma-separated, repeatable)")
    _add_set(p)
    p.add_argument("--fmi", type=int, default=2, choices=(2, 3), help="FMI version of the new FMU (default 2)")
    p.add_argument("--output", action="append", metavar="MEMBER.VAR",
                   help="also expose this member output (comma-separated, repeatable)")
    p.add_argument("--parameters", action="append", metavar="MEMBER.PAR",
                   help="expose these member parameters as tunable parameters (the others are baked in)")
    p.add_argument("--write-scenario", metavar="NEW.toml",
                   help="write the scenario with the subsystem replaced by the new FMU, connections rewired")
    p.add_argument("--container", choices=("auto", "fmpy", "master"), default="auto",
                   help="fmpy: FMPy's Container FMU (native; exact only where docs/exchange.md says); master: this "
                        "project's master in a PythonFMU FMU (exact for every subsystem; FMI 2.0); auto (default): "
                        "fmpy where it is exact, else master")
    p.add_argument("--allow-lag", action="store_true",
                   help="with --container fmpy (or auto, which then keeps fmpy): export even where FMPy's "
                        "container's timing differs from this master's tick (a feedthrough chain inside: one step "
                        "late; see docs/exchange.md); each difference is printed")
    p.set_defaults(func=cmd_export_fmu)


def cmd_export_osp(args) -> int:
    from orchestration.exchange.osp_write import OspExportError, main_export

    try:
        main_export(args.scenario, args.out, swaps=_parse_swaps(args.swap), overrides=_parse_sets(args.set),
                    stop=args.stop)
    except OspExportError as exc:
        raise UsageError(str(exc)) from None
    return EXIT_OK


def _add_export(sub, command: str, help: str, out_help: str, func) -> argparse.ArgumentParser:
    """``export-ssp``, ``export-osp``: a scenario in another format (options: --set, --swap, --stop); the parser."""
    p = sub.add_parser(command, help=help)
    p.add_argument("scenario")
    p.add_argument("out", help=out_help)
    _add_set(p)
    p.add_argument("--swap", action="append", metavar="COMP=PATH.fmu", help="replace a component's FMU in the export")
    p.add_argument("--stop", type=float, help="the stop time written (default: the scenario's) [s]")
    p.set_defaults(func=func)
    return p


def _add_map_and_path(p: argparse.ArgumentParser) -> None:
    p.add_argument("--map", action="append", metavar="[COMP:]OLD=NEW,...",
                   help="the swapped FMU's names for the scenario's port and parameter names (repeatable; COMP: "
                        "with several --swap)")
    p.add_argument("--fmu-path", action="append", metavar="DIR",
                   help="a folder to find FMUs named by a relative path in (repeatable; after the scenario's "
                        "folder, before its fmu_path, $MARINE_FMU_PATH and the project's fmus/)")


def _add_set(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", action="append", metavar="COMP.PARAM=VALUE", help="override a parameter (repeatable)")


def _loading_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--record", action="append", metavar="COMP.VAR", help="record this variable too (repeatable): an "
                   "output, local, input, parameter or array element, besides [output].variables or every output")
    p.add_argument("--algorithm", choices=ALGORITHMS,
                   help="replace the scenario's algorithm (an OSP configuration runs as libcosim: jacobi)")
    p.add_argument("--strict", action="store_true",
                   help="refuse an FMU whose model description does not conform to the standard (default: a warning)")
    p.add_argument("--isolate", action="store_true",
                   help="run the whole run (every FMU, the tick loop) in one helper process: a crash or hang "
                        "there is a named error and the rows so far are kept")


def _log_option(p: argparse.ArgumentParser) -> None:
    from orchestration.fmi.logs import DEFAULT_LEVEL, LEVELS
    p.add_argument("--log", choices=LEVELS, default=DEFAULT_LEVEL,
                   help="the FMUs' log messages printed on stderr: error, warning and above (default), info (every "
                        "status), debug (also every log category enabled); run.json keeps the counts and last messages")


def _format_option(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument("--format", dest="formats", default=default, metavar="csv,npz,mat,h5",
                   help=f"the files the table is written as (default {default}; a sweep's runs are always npz "
                        "too): csv, npz, mat (MATLAB), h5 (HDF5, the hdf5 extra); docs/command-line.md#result-files")


def _add_run(sub) -> None:
    p = sub.add_parser("run", help="check, then run a scenario; write results (CSV, NPZ, run.json) and a plot",
                       epilog=EXIT_CODES_HELP)
    p.add_argument("scenario")
    p.add_argument("--out", help="output folder (default: results/<scenario name>/ beside the scenario; for one "
                                 "inside the project, the project's results/<scenario name>/)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace another scenario's results in the output folder (default: refused, exit 2)")
    p.add_argument("--no-fmi", action="store_true", help="run the blocks' Python classes in-process, same loop")
    _add_set(p)
    p.add_argument("--stop", type=float, help="stop earlier than the scenario's stop time [s] (an OSP configuration's stop time)")
    _loading_options(p)
    p.add_argument("--swap", action="append", metavar="COMP=PATH.fmu",
                   help="replace a component's FMU for this run (after the same diff as check --swap)")
    _add_map_and_path(p)
    p.add_argument("--profile", action="store_true",
                   help="time doStep/get/set per component, print a table, write profile.csv; with --no-fmi, "
                        "run both ways and show the FMI boundary's cost per block (the difference)")
    p.add_argument("--timeout", type=float, metavar="S",
                   help="wall-clock budget [s]: a run that takes longer stops (also one stuck inside an FMU "
                        "call), exit 1, the rows so far kept")
    p.add_argument("--no-plot", action="store_true", help="do not write the overview plot")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    _log_option(p)
    _format_option(p, "csv,npz")
    p.set_defaults(func=cmd_run)


def _add_sweep(sub) -> None:
    p = sub.add_parser("sweep", help="run a parameter sweep / Monte Carlo of a scenario (serially or on Dask); resumes")
    p.add_argument("sweep", help="a sweep file (scenarios/sweeps/*.toml)")
    p.add_argument("--workers", type=int, help="local processes (default: one per core; 1 = serially, no Dask)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster (tcp://host:port)")
    p.add_argument("--out", help="output folder (default: results/sweeps/<sweep name>/ beside the sweep file; "
                                 "for one inside the project, the project's)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace another sweep's results in the output folder (default: refused, exit 2)")
    p.add_argument("--limit", type=int, help="run at most N of the pending runs (start again to continue)")
    p.add_argument("--retry-failed", action="store_true", help="run again the runs recorded as failed")
    p.add_argument("--no-plot", action="store_true", help="do not write the metric plots")
    p.add_argument("--isolate", action="store_true",
                   help="run each run in a helper process (every FMU, the tick loop): a crash fails that run only")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    _log_option(p)
    _format_option(p, "npz")
    p.set_defaults(func=cmd_sweep)


def make_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m orchestration",
                                 description="Co-simulate marine control blocks (FMI 2.0/3.0) from scenario files.", epilog=EXIT_CODES_HELP)
    ap.add_argument("--version", action="version", version=f"marine-fmu {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")

    _add_run(sub)

    p = sub.add_parser("check", help="validate a scenario against the FMUs' model descriptions (nothing is run)")
    p.add_argument("scenario")
    p.add_argument("--no-fmi", action="store_true", help="check against the Python blocks instead of the FMUs")
    _add_set(p)
    p.add_argument("--swap", action="append", metavar="COMP=PATH.fmu",
                   help="diff a replacement FMU's interface against COMP's for this scenario (exit 2 if unsafe)")
    _add_map_and_path(p)
    p.add_argument("--stop", type=float, help="check a run stopped earlier, as run --stop [s] (an OSP "
                                              "configuration's stop time)")
    _loading_options(p)
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("info", help="an FMU's variables with causality, unit, start and description")
    p.add_argument("fmu", help="path to a .fmu, or the name of a built block")
    p.set_defaults(func=cmd_info)

    sub.add_parser("list", help="shipped scenarios and built FMUs").set_defaults(func=cmd_list)

    _add_export(sub, "export-ssp", "write a scenario as an SSP archive (SystemStructure.ssd + the FMUs)",
                "the .ssp file to write", cmd_export_ssp).add_argument(
        "--ssp-version", choices=("1.0", "2.0"), default="1.0", help="the SSP version written (default 1.0)")
    sub.choices["export-ssp"].add_argument(
        "--inline-parameters", action="store_true",
        help="FMU copies whose defaults are the scenario's values, for tools that ignore parameter bindings (FMPy)")
    _add_export_fmu(sub)
    _add_export(sub, "export-osp", "write a scenario as an Open Simulation Platform configuration "
                "(OspSystemStructure.xml, the FMUs, their OSP model descriptions)",
                "the folder to write into (created if missing)", cmd_export_osp)

    _add_sweep(sub)

    p = sub.add_parser("build", help="build the project's FMUs into fmus/ (as `make fmus`), or user blocks: build FILE.py")
    p.add_argument("files", nargs="*", metavar="FILE.py", help="user block files (docs/user-blocks.md)")
    p.add_argument("--force", action="store_true")
    p.set_defaults(func=cmd_build)
    return ap


def main(argv: list[str] | None = None, supervised: bool = False) -> int:
    """The command line; ``supervised`` (``python -m orchestration``, the ``marine-fmu`` command):
    ``run`` executes in a child process watched by this one (orchestration/supervise.py), so that a
    crash, ``exit()`` or hang inside an FMU is a named failure, and the process then ends with the
    exit code (it does not return). Called as a function (``main(argv)``), in-process."""
    ap = make_parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:  # argparse: usage errors exit 2, --help exits 0
        return int(exc.code or 0)
    if not getattr(args, "func", None):
        ap.print_help()
        return EXIT_USAGE
    if supervised and args.command == "run":
        from orchestration.fmi.loader import exit_process
        from orchestration.supervise import supervise
        # The parent ends at once when the child has: it has nothing of its own to finalise, and
        # the interpreter's teardown of the modules it imported would add a quarter of a second.
        with supervisor_lock(_run_out(args)):
            code = supervise(lambda: _dispatch(args))
        exit_process(code, force=True)
    return _dispatch(args)


def _dispatch(args) -> int:
    try:
        with checked_stdout():
            code = args.func(args)
            sys.stdout.flush()   # inside the try: a closed pipe shows here, not at the interpreter's exit
        return code
    except (ScenarioError, UsageError) as exc:
        say(f"error: {exc}")
        return EXIT_USAGE
    except KeyboardInterrupt:
        say("interrupted by the user")
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader went away (`info FMU | head`): what it read is all it wanted. Point stdout
        # at /dev/null so the interpreter's final flush does not raise a second time.
        silence_stdout()
        return EXIT_OK
    except StdoutError as exc:
        silence_stdout()
        say(f"error: {exc}")
        return EXIT_FAIL
    except OSError as exc:   # a full disk, a file too large: the command failed, not its input
        line = write_failure(exc)
        if line is None:
            raise
        say(f"error: {line}")
        return EXIT_FAIL


def script() -> int:
    """The installed ``marine-fmu`` command (pyproject's ``[project.scripts]``): ``main`` ended
    through exit_main, as ``python -m orchestration`` is, so a run that loaded PythonFMU libraries
    cannot turn its exit code into a SIGABRT at interpreter exit (fmi/loader.exit_process)."""
    from orchestration.master.execution import exit_main
    return exit_main(main(supervised=True))


if __name__ == "__main__":
    raise SystemExit(script())
