"""The report stage: the whole run on one page, OUTPUT/NAME/report.html.

Gathers what the run wrote (the path, each segment's locus, the stage times, POV-Ray's logs,
the config as written) and the keyframes' attractors, and hands them to
:func:`pipeline.formats.report_page.report_html`, which builds the page.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..formats.files import read_text_or_none, write_atomic
from ..formats.locus_npz import read_locus
from ..formats.path_csv import read_path
from ..formats.preview import attractor_image
from ..formats.report_page import (KeyframeView, RenderFigures, ReportData, SegmentView,
                                   png_data_uri, report_html)
from ..maths.parallel import usable_cores
from .graph import STAGES

if TYPE_CHECKING:
    from ..engine.runner import Pipeline

__all__ = ["compute_report", "render_figures"]

# The keyframes' pictures: enough points for a clear 240-pixel image in a tenth of a second.
_KEYFRAME_SIZE = 240
_KEYFRAME_POINTS = 150_000

# A frame log's first line and POV-Ray's own CPU figures in it (see tools/povray.py).
_LOG_HEAD = re.compile(r"seconds ([0-9.]+) exit \d+ started ([0-9.]+)")
_LOG_CPU = re.compile(r"([0-9.]+) CPU-seconds total")
# Slack when telling the frames of the last render from older ones by their start times.
_SLACK_S = 1.0


def render_figures(logs: list[Path], *, render_wall: float | None, cores: int,
                   local: bool = True) -> RenderFigures | None:
    """POV-Ray's CPU-seconds for the frames of the last render, and the render efficiency.

    Efficiency = sum of POV-Ray's CPU-seconds / (the render stage's wall time x cores).
    ``render_wall`` is that wall time (timings.json); only the frames whose logs started
    within it count (a rerun that rendered three frames is judged on those three).  Without
    it, the span of the logs, from the first start to the last end, stands in.  Frames
    rendered elsewhere (``local`` False: on Dask) ran on other machines' cores, so their
    efficiency is not stated.  None when no log holds POV-Ray's figures.
    """
    runs = []
    for log in logs:
        text = read_text_or_none(log)
        head = _LOG_HEAD.search(text or "")
        figures = _LOG_CPU.findall(text or "")
        # A frame without POV-Ray's figures was made by another renderer: not counted.
        if head and figures:
            seconds, started = float(head.group(1)), float(head.group(2))
            runs.append((started, started + seconds, sum(float(x) for x in figures)))
    if not runs:
        return None
    last_end = max(end for _, end, _ in runs)
    if render_wall:
        runs = [r for r in runs if r[0] >= last_end - render_wall - _SLACK_S]
        wall = render_wall
    else:
        wall = last_end - min(start for start, _, _ in runs)
    cpu = sum(c for _, _, c in runs)
    efficiency = cpu / (wall * cores) if wall > 0 and local else None
    return RenderFigures(cpu_seconds=cpu, wall_seconds=wall, cores=cores, frames=len(runs),
                         efficiency=efficiency,
                         where="" if local else "rendered on Dask, not on these cores")


def _stage_times(path: Path) -> list[tuple[str, float]]:
    """(stage, seconds) in the table's order, for the stages timings.json has."""
    try:
        timings = json.loads(read_text_or_none(path) or "{}")
    except ValueError:
        timings = {}
    if not isinstance(timings, dict):
        timings = {}
    # The report's own time is of its previous run: not a figure of this one.
    times = [(s.name, float(timings[s.name])) for s in STAGES
             if s.name != "report" and isinstance(timings.get(s.name), (int, float))]
    return times


def compute_report(run: "Pipeline") -> None:
    config, ws = run.config, run.ws
    started = time.time()
    path = read_path(ws.path_csv)
    ends = config.segment_ends()
    names = [ifs.name for ifs in config.keyframes]
    segments = []
    for k, (a, b) in enumerate(ends):
        locus = read_locus(ws.locus_npz(k))
        segments.append(SegmentView(start=names[a], end=names[b], u=locus.u, v=locus.v,
                                    connected=np.asarray(locus.connected, bool)))
    first_frames = [int(np.flatnonzero(path.segment == k)[0]) if (path.segment == k).any()
                    else config.frames - 1 for k in range(len(ends))]
    keyframes = []
    for k, ifs in enumerate(config.keyframes):
        frame = first_frames[k] if k < len(first_frames) else config.frames - 1
        image = attractor_image(ifs, size=_KEYFRAME_SIZE, n_points=_KEYFRAME_POINTS,
                                seed=config.seed)
        keyframes.append(KeyframeView(name=ifs.name, source=ifs.source, maps=ifs.n_maps,
                                      hold=config.holds[k], frame=frame,
                                      image_uri=png_data_uri(image)))
    times = _stage_times(ws.timings)
    render = render_figures([ws.frame_log(k) for k in range(config.frames)],
                            render_wall=dict(times).get("render"), cores=usable_cores(),
                            local=config.render.executor != "dask")
    config_file = Path(config.file)
    data = ReportData(
        name=config.name, description=config.description or "",
        config_file=config_file.name, config_text=read_text_or_none(config_file) or "",
        frames=config.frames, fps=config.fps, width=config.render.width,
        height=config.render.height, style=config.style, loop=config.loop,
        movie=ws.movie.name, movie_bytes=ws.movie.stat().st_size if ws.movie.exists() else 0,
        contact=ws.contact.name if ws.contact.exists() else None,
        frame_pattern=f"{ws.frames_dir.name}/frame_{{:04d}}.png",
        path_segment=path.segment, path_u=path.u, path_v=path.v,
        path_connected=path.connected, path_clearance=path.clearance,
        segments=segments, keyframes=keyframes, stage_times=times, render=render,
        locus_resolution=config.locus.resolution)
    write_atomic(ws.report, report_html(data))
    run.say(f"report: {ws.report}, {time.time() - started:.1f} s")
