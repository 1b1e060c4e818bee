"""The command line: ``python -m pipeline COMMAND ...`` (or ``fractal-morph COMMAND ...``).

One command per stage of the table in ``pipeline.stages.graph`` (each brings the stages before
it up to date first), and ``check``, ``inspect``, ``morph``, ``plan``, ``stages``, ``slurm``
and ``render-frame`` (Make's per-frame command).  Bad input ends in one line on stderr that
names the file, the key and the rule, and exit status 2; a stage that fails (a frame POV-Ray
could not render) exits 1.
"""

from __future__ import annotations

import argparse
import os
import json
import sys
from pathlib import Path

from .stages.graph import FRAME_STAGE, STAGES

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, status 2, like every other bad input
        self.exit(2, f"{self.prog}: {message}\n")


def _render_options(sub: argparse.ArgumentParser) -> None:
    """The options of the per-frame stage's command."""
    sub.add_argument("--frames", metavar="A-B", help="only these frames (0-based, inclusive)")
    sub.add_argument("--shard", metavar="I/N", help="only the I-th of N balanced shares "
                     "(I from 0), e.g. from an array job's task id")
    sub.add_argument("--workers", type=int, help="parallel POV-Ray processes "
                     "(render.workers; 0: as many as the cores allow)")
    sub.add_argument("--executor", choices=("local", "dask"), help="where frames render "
                     "(default: render.executor)")
    sub.add_argument("--address", help="Dask scheduler address, e.g. tcp://host:8786")
    sub.add_argument("--quiet", action="store_true", help="no progress bar")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m pipeline", description="Fractal metamorphosis pipeline: "
                     "morph one IFS into another along a connected path and film it.")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def command(name: str, help_text: str, *, config: bool = True) -> argparse.ArgumentParser:
        sub = commands.add_parser(name, help=help_text, description=help_text)
        if config:
            sub.add_argument("config", help="a config file, or a name in configs/")
            sub.add_argument("--quality", choices=("draft", "final"),
                             help="the config's quality preset (default: its quality key)")
        sub.add_argument("--output", default="output", metavar="DIR",
                         help="output root; results go under DIR/NAME/ (default: output)")
        return sub

    command("check", "validate a config and print a short summary")
    sub = command("inspect", "describe an IFS file (dimension, maps, contraction, bbox, "
                  "connectedness)", config=False)
    sub.add_argument("ifs", help="an IFS YAML file")
    sub.add_argument("--json", action="store_true", help="print JSON")
    sub.add_argument("--png", metavar="FILE", help="write a preview of the attractor")
    sub.add_argument("--seed", type=int, default=0, help="chaos-game seed for bbox and preview")
    sub = command("morph", "print the IFS T(U, V) of a config as an IFS YAML document")
    sub.add_argument("--at", nargs=2, type=float, required=True, metavar=("U", "V"))
    sub.add_argument("--segment", type=int, default=0, metavar="K",
                     help="which segment's family (keyframe K to K + 1; default 0)")
    sub = command("plan", "write the stage keys and the Make include for a config")
    sub.add_argument("--makefile", metavar="FILE", help="where to write the Make include")
    sub.add_argument("--jobs", type=int, help="parallel jobs Make will run (frame groups)")
    sub.add_argument("--then", choices=[s.name for s in STAGES if not s.per_frame],
                     metavar="STAGE", help="then bring STAGE up to date in this process, as "
                     "`python -m pipeline STAGE` would (what make does from nothing)")
    for stage in STAGES:
        sub = command(stage.name, stage.doc)
        if stage.per_frame:
            _render_options(sub)
    sub = command("stages", "list the stages: what each depends on and writes", config=False)
    sub.add_argument("--make-help", action="store_true", help="one line per Make goal")
    commands.add_parser("render-frame", add_help=False,
                        help="render frames of an already planned config (for make)")
    sub = command("slurm", "write SLURM jobs (prepare, frames array, movie) under "
                  "DIR/NAME/slurm/")
    sub.add_argument("--submit", action="store_true", help="submit them with sbatch")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    # SIGINT and SIGTERM stop every POV-Ray and ffmpeg at once, with no retry, and end in one
    # line and status 130 or 143 (standard library only: the fast path below needs it too).
    from .engine.signals import interrupted_status, stop_on_signals
    with stop_on_signals():
        try:
            if argv[:1] == ["render-frame"]:
                # The fast path, run once per group of frames by make: no numpy, no config.
                from .engine.frames import render_frame_command
                return render_frame_command(argv[1:])
            args = _parser().parse_args(argv)
            if args.command == "stages":
                return _stages(args.make_help)
            from .formats.errors import InputError, StageFailed
            try:
                return _run(args)
            except InputError as exc:
                print(f"error: {exc}", file=sys.stderr)
                return 2
            except StageFailed as exc:
                print(f"error: {exc}", file=sys.stderr)
                return 1
            except OSError as exc:  # a path the user gave that cannot be read or written
                print(f"error: {exc}", file=sys.stderr)
                return 2
        except KeyboardInterrupt:
            print("interrupted", file=sys.stderr, flush=True)
            return interrupted_status()


def _run(args: argparse.Namespace) -> int:
    from .formats.config import load_config
    from .formats.errors import InputError

    if args.command == "inspect":
        return _inspect(args)
    config = load_config(args.config, quality=getattr(args, "quality", None))
    if args.command == "check":
        return _check(config)
    if args.command == "morph":
        from .engine.runner import Pipeline
        from .formats.ifs_file import ifs_to_yaml
        u, v = args.at
        for name, value in (("U", u), ("V", v)):
            if not 0.0 <= value <= 1.0:
                raise InputError("--at", name, "must be between 0 and 1", value)
        if not 0 <= args.segment < config.segments:
            raise InputError("--segment", None, f"must be a segment of {config.name}: 0 to "
                             f"{config.segments - 1}", args.segment)
        pipeline = Pipeline(config, args.output, quiet=True)
        pipeline.update("correspondence")       # which map becomes which, as the film has it
        family = pipeline.sequence.families[args.segment]
        sys.stdout.write(ifs_to_yaml(family.at(u, v, name=f"{config.name}-at")))
        return 0
    if args.command == "plan":
        status = _plan(config, args.output, args.makefile, args.jobs)
        if status or not args.then:
            return status
        # The goal Make would start another Python process for once it has read the plan:
        # that process would import what this one has, 0.2 s before the first frame.
        args.command = args.then
    from .engine.allocator import keep_freed_memory
    from .engine.runner import Pipeline
    keep_freed_memory()          # before the stages' arrays, and the workers they fork
    pipeline = Pipeline(config, args.output)
    if args.command == "slurm":
        return _slurm(pipeline, args)
    from .stages.graph import stage
    with pipeline.one_pass():       # the goal's parts need not check its stages again
        if stage(args.command).per_frame:
            frames, options = _render_arguments(config, args)
            pipeline.update(args.command, frames, **options)
        else:
            pipeline.update(args.command)
        for part in STAGES:
            if part.part_of == args.command:
                pipeline.update(part.name)
    return 0


def _render_arguments(config, args: argparse.Namespace) -> tuple[list[int], dict]:
    """The frames and render options a command line asks for, checked by the config's rules."""
    from .engine.frames import parse_frame_range, parse_shard, shard_frames
    from .formats.config import check_setting
    from .formats.errors import InputError
    frames = list(range(config.frames))
    try:
        if args.frames is not None:
            frames = parse_frame_range(args.frames, config.frames)
        if args.shard is not None:
            frames = shard_frames(frames, *parse_shard(args.shard))
    except ValueError as exc:
        raise InputError("command line", None, str(exc)) from None
    if args.workers is not None:
        check_setting("render.workers", args.workers, origin="command line",
                      shown_as="--workers")
    if args.address is not None:
        check_setting("render.address", args.address, origin="command line",
                      shown_as="--address")
    return frames, dict(workers=args.workers or None, progress=not args.quiet,
                        executor=args.executor or ("dask" if args.address else None),
                        address=args.address)


def _slurm(pipeline, args) -> int:
    import os
    import subprocess
    from .formats.checkout import REPO_ROOT
    from .formats.files import write_atomic
    from .tools.slurm import slurm_scripts

    ws = pipeline.ws
    scripts = slurm_scripts(config_path=pipeline.config.file.resolve(),
                            output=Path(args.output).resolve(), root=ws.root.resolve(),
                            repo=REPO_ROOT, python=sys.executable,
                            frames=pipeline.frames,
                            cluster_settings=pipeline.config.value("cluster"))
    folder = ws.root / "slurm"
    for name, text in scripts.items():
        write_atomic(folder / name, text)
        os.chmod(folder / name, 0o755)
    print(f"wrote {', '.join(sorted(scripts))} in {folder}")
    if args.submit:
        from shutil import which
        if which("sbatch") is None:
            print("error: sbatch not found: run this on a SLURM login node", file=sys.stderr)
            return 2
        return subprocess.run(["bash", str(folder / "submit.sh")]).returncode
    return 0


def _check(config) -> int:
    print(f"{config.file}: ok")
    print(f"  name      {config.name}")
    for k, (ifs, hold) in enumerate(zip(config.keyframes, config.holds)):
        held = f", shown {hold} frames" if hold > 1 else ""
        print(f"  keyframe {k} {ifs.name} ({ifs.dimension}-D, {ifs.n_maps} maps{held})")
    if config.loop:
        print("  loop      back to keyframe 0")
    print(f"  frames    {config.frames} at {config.fps} fps, seed {config.seed}, "
          f"style {config.style}")
    r = config.render
    print(f"  render    {r.width} x {r.height}, quality {r.quality}, antialias {r.antialias}")
    print(f"  locus     {config.locus.resolution}^2 cells, tolerance {config.locus.tolerance}, "
          f"{config.locus.refine}")
    p = config.path
    print(f"  path      {p.mode}, route {p.route}, pacing {p.pacing}, ease {p.ease}")
    blur = config.motion_blur
    blurred = (f", motion blur {blur.samples} sub-frames over {blur.shutter:g}"
               if blur.samples > 1 else "")
    print(f"  quality   {config.quality}{blurred}, camera orbit {config.camera.orbit:g} degrees")
    return 0


def _inspect(args: argparse.Namespace) -> int:
    import numpy as np
    from .formats.config import check_setting
    from .formats.ifs_file import load_ifs
    from .maths.connectivity import DEFAULT_TOLERANCE, is_connected
    from .maths.ifs import attractor_bbox, contraction_factors

    check_setting("seed", args.seed, origin="command line", shown_as="--seed")
    ifs = load_ifs(args.ifs)
    bbox = attractor_bbox(ifs, seed=args.seed)
    report = {
        "name": ifs.name,
        "dimension": ifs.dimension,
        "maps": ifs.n_maps,
        "contraction": float(contraction_factors(ifs.linear).max()),
        "bbox": bbox.tolist(),
        "connected": bool(is_connected(ifs.linear, ifs.translation,
                                       tolerance=DEFAULT_TOLERANCE)),
        "tolerance": DEFAULT_TOLERANCE,
    }
    if args.png:
        from .formats.preview import write_preview
        write_preview(ifs, Path(args.png), seed=args.seed)
        report["png"] = args.png
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        low, high = np.asarray(report["bbox"])
        print(f"{report['name']}: {report['dimension']}-D IFS with {report['maps']} maps")
        print(f"  contraction  {report['contraction']:.6g}")
        print(f"  bbox         {np.array2string(low, precision=4)} .. "
              f"{np.array2string(high, precision=4)}")
        print(f"  connected    {'yes' if report['connected'] else 'no'} "
              f"(tolerance {DEFAULT_TOLERANCE} x diameter)")
        if args.png:
            print(f"  preview      {args.png}")
    return 0


def _stages(make_help: bool) -> int:
    """The stage table, for people (and for `make help`)."""
    for s in STAGES:
        if make_help:
            width = max(len(t.make_goal) for t in STAGES) + 2
            print(f"  {s.make_goal:<{width}}{s.doc}")
            continue
        after = ", ".join(s.after) or "-"
        print(f"{s.name}: {s.doc}")
        print(f"  after   {after}{'  (each frame keyed by its own inputs)' if s.per_frame else ''}")
        print(f"  config  {', '.join(s.config)}")
        if s.files:
            print(f"  files   {', '.join(s.files)}")
        print(f"  writes  {', '.join(s.writes)}")
        print(f"  code    {s.run}")
    return 0


def _plan(config, output: str, makefile: str | None, jobs: int | None) -> int:
    from .engine.keys import digest, key_documents, write_key_files
    from .engine.makefile import make_include
    from .formats.files import write_if_changed
    from .formats.workspace import Workspace

    ws = Workspace(output, config.name, segments=config.segments)
    docs = key_documents(config.value)
    write_key_files(ws, docs)
    if makefile:
        from .engine.frames import default_workers
        digests = {name: digest(doc) for name, doc in docs.items()}
        r = config.render
        jobs = jobs or 1
        # Make runs `jobs` groups at once; each keeps its share of the POV-Rays running.
        per_group = max(1, (r.workers or default_workers(jobs, r.threads)) // jobs)
        render_args = (f"--style {config.style} --width {r.width} --height {r.height} "
                       f"--quality {r.quality} --antialias {r.antialias} "
                       f"--threads {r.threads} --retries {r.retries} --timeout {r.timeout} "
                       f"--workers {per_group} --stage-digest {digests[FRAME_STAGE]}")
        write_if_changed(makefile, make_include(ws, frames=config.frames, digests=digests,
                                                jobs=jobs, render_args=render_args,
                                                executor=r.executor, sources=config.sources))
        # Make re-plans when a source is newer than the include: say it is up to date now.
        os.utime(makefile)
    return 0
