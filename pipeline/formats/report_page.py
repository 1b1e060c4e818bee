"""report.html: one page that shows a whole run, built as text from the run's figures.

The page is self-contained: its style sheet and script are inline, the keyframes' pictures
are embedded (``data:`` PNGs), and the movie, the contact sheet and the frames are referenced
relatively (``NAME.mp4``, ``contact.png``, ``frames/frame_NNNN.png``), so the folder opens
from disk (``file://``) anywhere it is copied, with no network at all.

Each segment's connectedness locus is drawn as inline SVG (u across, v up; connected cells
in the colours of ``locus.png``), with the segment's stretch of the path over it, one circle
per frame (``id="point-K"`` for frame K).  The script reads the path from JSON embedded in the
page: hovering near a point shows that frame's image, its (u, v), whether it is connected and
its clearance; clicking it (or the arrow keys, or the slider) makes it the current frame and
scrubs the movie there (``currentTime = (K + 0.5) / fps``, the middle of the frame); while the
movie plays, the current frame follows it.

The style sheet and script are Python strings here rather than files beside this module: the
stage's key hashes the source of the modules it imports, so an edit to either makes every
report stale, as an edit to any other stage's code does.
"""

from __future__ import annotations

import base64
import html
import json
import math
import struct
import zlib
from dataclasses import dataclass, field
from urllib.parse import quote

import numpy as np

from .figures import CONNECTED_COLOUR, DISCONNECTED_COLOUR

__all__ = ["KeyframeView", "SegmentView", "RenderFigures", "ReportData", "report_html",
           "png_data_uri"]


@dataclass(frozen=True)
class KeyframeView:
    """One keyframe as the page shows it."""

    name: str
    source: str
    maps: int
    hold: int
    frame: int
    """The frame that shows it (the first of its segment; the last frame for the end of a
    film that is not a loop)."""
    image_uri: str
    """Its attractor as a ``data:`` URI."""


@dataclass(frozen=True)
class SegmentView:
    """One segment's locus: ``connected[j, i]`` at (``u[i]``, ``v[j]``)."""

    start: str
    end: str
    u: np.ndarray
    v: np.ndarray
    connected: np.ndarray


@dataclass(frozen=True)
class RenderFigures:
    """What POV-Ray's own logs say about the last render.

    ``efficiency`` = ``cpu_seconds`` / (``wall_seconds`` x ``cores``): the share of the cores
    the render held that POV-Ray kept busy (None when it cannot be stated).
    """

    cpu_seconds: float
    wall_seconds: float
    cores: int
    frames: int
    efficiency: float | None
    where: str = ""


@dataclass(frozen=True)
class ReportData:
    """Everything the page shows; paths are relative to the page's folder."""

    name: str
    description: str
    config_file: str
    config_text: str
    frames: int
    fps: int
    width: int
    height: int
    style: str
    loop: bool
    movie: str
    movie_bytes: int
    contact: str | None
    frame_pattern: str
    """The frames' relative paths, ``str.format``-ed with the frame number."""
    path_segment: np.ndarray
    path_u: np.ndarray
    path_v: np.ndarray
    path_connected: np.ndarray
    path_clearance: np.ndarray
    segments: list[SegmentView]
    keyframes: list[KeyframeView]
    stage_times: list[tuple[str, float]] = field(default_factory=list)
    render: RenderFigures | None = None
    locus_resolution: int = 0


def png_data_uri(pixels: np.ndarray) -> str:
    """An RGB image, (height, width, 3) floats in [0, 1] or uint8, as a ``data:`` PNG URI."""
    pixels = np.asarray(pixels)
    if pixels.dtype != np.uint8:
        pixels = np.clip(np.rint(pixels.astype(np.float64) * 255.0), 0, 255).astype(np.uint8)
    pixels = np.ascontiguousarray(pixels[..., :3])
    height, width = pixels.shape[:2]
    # Filter type 0 (none) on every row: what zlib then compresses.
    raw = b"".join(b"\0" + pixels[row].tobytes() for row in range(height))

    def chunk(kind: bytes, body: bytes) -> bytes:
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    png = (b"\x89PNG\r\n\x1a\n"
           + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
           + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


# --- the SVG of one locus --------------------------------------------------------------------

# The plot's square in SVG units (u = 0..1 -> x = 0..PLOT, v = 0..1 -> y = PLOT..0), and the
# margins that hold the ticks and axis titles.
_PLOT = 1000
_VIEW = (-200, -30, 1240, 1200)


def _x(u: float) -> float:
    return round(float(u) * _PLOT, 2)


def _y(v: float) -> float:
    return round((1.0 - float(v)) * _PLOT, 2)


def _cells_path(segment: SegmentView) -> str:
    """The disconnected cells as one SVG path: a rectangle per run of cells in a row."""
    u, v = np.asarray(segment.u, float), np.asarray(segment.v, float)
    du = (u[-1] - u[0]) / max(len(u) - 1, 1)
    dv = (v[-1] - v[0]) / max(len(v) - 1, 1)
    parts = []
    for j, row in enumerate(np.asarray(segment.connected, bool)):
        off = np.flatnonzero(~row)
        if not off.size:
            continue
        # Runs of consecutive disconnected cells.
        breaks = np.flatnonzero(np.diff(off) > 1)
        for first, last in zip(np.r_[off[0], off[breaks + 1]], np.r_[off[breaks], off[-1]]):
            x0, x1 = _x(u[first] - du / 2), _x(u[last] + du / 2)
            y0, y1 = _y(v[j] + dv / 2), _y(v[j] - dv / 2)
            parts.append(f"M{x0} {y0}H{x1}V{y1}H{x0}Z")
    return "".join(parts)


def _locus_svg(k: int, segment: SegmentView, data: ReportData) -> str:
    u, v = np.asarray(segment.u, float), np.asarray(segment.v, float)
    du = (u[-1] - u[0]) / max(len(u) - 1, 1) / 2
    dv = (v[-1] - v[0]) / max(len(v) - 1, 1) / 2
    left, right, top, bottom = _x(u[0] - du), _x(u[-1] + du), _y(v[-1] + dv), _y(v[0] - dv)
    frames = np.flatnonzero(data.path_segment == k)
    out = [f'<svg class="locus" id="locus-{k}" data-segment="{k}" '
           f'viewBox="{" ".join(map(str, _VIEW))}" role="img" '
           f'aria-label="segment {k + 1}: connectedness locus and path">',
           f'<rect class="cells-on" x="{left}" y="{top}" width="{right - left}" '
           f'height="{bottom - top}"/>',
           f'<path class="cells-off" d="{_cells_path(segment)}"/>',
           f'<rect class="frame" x="{left}" y="{top}" width="{right - left}" '
           f'height="{bottom - top}"/>']
    for t in (0.0, 0.25, 0.5, 0.75, 1.0):
        label = f"{t:g}"
        out.append(f'<line class="tick" x1="{_x(t)}" y1="{bottom}" x2="{_x(t)}" '
                   f'y2="{bottom + 18}"/><text class="tick-label" x="{_x(t)}" '
                   f'y="{bottom + 62}" text-anchor="middle">{label}</text>')
        out.append(f'<line class="tick" x1="{left - 18}" y1="{_y(t)}" x2="{left}" '
                   f'y2="{_y(t)}"/><text class="tick-label" x="{left - 30}" '
                   f'y="{_y(t) + 14}" text-anchor="end">{label}</text>')
    out.append(f'<text class="axis-title" x="{_PLOT / 2}" y="{bottom + 130}" '
               f'text-anchor="middle">u (linear parts)</text>')
    out.append(f'<text class="axis-title" transform="translate({left - 150} {_PLOT / 2}) '
               f'rotate(-90)" text-anchor="middle">v (translations)</text>')
    # The route: the segment's frames and its end, the next keyframe (in the next segment).
    route = [(data.path_u[f], data.path_v[f]) for f in frames]
    if route and route[-1] != (1.0, 1.0):
        route.append((1.0, 1.0))
    points = " ".join(f"{_x(a)},{_y(b)}" for a, b in route)
    out.append(f'<polyline class="route-halo" points="{points}"/>'
               f'<polyline class="route" points="{points}"/>')
    out.append(f'<circle class="end" cx="{_x(1)}" cy="{_y(1)}" r="16"/>')
    out.append('<g class="points">')
    for f in frames:
        state = "on" if data.path_connected[f] else "off"
        out.append(f'<circle id="point-{f}" class="point {state}" data-frame="{f}" '
                   f'cx="{_x(data.path_u[f])}" cy="{_y(data.path_v[f])}" r="11"/>')
    out.append('</g><circle class="hover-ring" r="26" cx="-9999" cy="-9999"/>'
               '<circle class="now-ring" r="24" cx="-9999" cy="-9999"/></svg>')
    return "".join(out)


def _segment_caption(k: int, segment: SegmentView, data: ReportData) -> str:
    frames = np.flatnonzero(data.path_segment == k)
    if not frames.size:
        return "no frames"
    off = int((~data.path_connected[frames]).sum())
    clear = data.path_clearance[frames]
    finite = clear[np.isfinite(clear)]
    least = f"least clearance {finite.min():.3f}" if finite.size else "no disconnected cell"
    verdict = ("every frame connected" if not off
               else f'<span class="warn">{off} frame{"s" if off > 1 else ""} disconnected</span>')
    return (f"frames {frames[0]}&ndash;{frames[-1]} &middot; {verdict} &middot; {least} "
            f"&middot; {len(segment.u)} &times; {len(segment.v)} cells")


# --- the page ----------------------------------------------------------------------------


def _e(value: object) -> str:
    return html.escape(str(value), quote=True)


def _duration(seconds: float) -> str:
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, rest = divmod(seconds, 60)
    return f"{int(minutes)} min {rest:.0f} s"


def _size(count: int) -> str:
    for unit in ("bytes", "KB", "MB", "GB"):
        if count < 1000 or unit == "GB":
            return f"{count:.0f} {unit}" if unit == "bytes" else f"{count:.1f} {unit}"
        count /= 1000
    return ""


def _highlight_yaml(text: str) -> str:
    """The config's text, escaped, with its comments and keys marked for the style sheet."""
    lines = []
    for line in text.splitlines():
        quote_char, cut = "", len(line)
        for i, ch in enumerate(line):
            if quote_char:
                quote_char = "" if ch == quote_char else quote_char
            elif ch in "\"'":
                quote_char = ch
            elif ch == "#" and (i == 0 or line[i - 1] in " \t"):
                cut = i
                break
        body, comment = line[:cut], line[cut:]
        head, sep, rest = body.partition(":")
        if sep and head.strip() and all(c.isalnum() or c in "_- " for c in head.strip("- ")):
            body_html = f'<span class="k">{_e(head)}</span>:{_e(rest)}'
        else:
            body_html = _e(body)
        lines.append(body_html + (f'<span class="c">{_e(comment)}</span>' if comment else ""))
    return "\n".join(lines)


def _facts(data: ReportData) -> str:
    seconds = data.frames / data.fps
    facts = [f"{data.frames} frames", f"{data.fps} fps, {seconds:.1f} s",
             f"{data.width} &times; {data.height}",
             f"{len(data.keyframes)} keyframes{', loop' if data.loop else ''}",
             f"style {_e(data.style)}"]
    return "".join(f"<li>{f}</li>" for f in facts)


def _stage_rows(data: ReportData) -> str:
    if not data.stage_times:
        return '<p class="muted">No stage times recorded (timings.json is missing).</p>'
    longest = max(seconds for _, seconds in data.stage_times) or 1.0
    total = sum(seconds for _, seconds in data.stage_times)
    rows = "".join(
        f'<tr><th scope="row">{_e(name)}</th><td class="num">{seconds:.2f} s</td>'
        f'<td class="bar-cell"><span class="bar" style="width:{100 * seconds / longest:.1f}%">'
        f'</span></td></tr>' for name, seconds in data.stage_times)
    return (f'<table class="stages" id="stage-times"><thead><tr><th>stage</th><th>wall</th>'
            f'<th></th></tr></thead><tbody>{rows}</tbody><tfoot><tr><th>sum</th>'
            f'<td class="num">{total:.2f} s</td><td></td></tr></tfoot></table>')


def _figures(data: ReportData) -> str:
    cards = [("Frames", f"{data.frames}", f"at {data.fps} fps"),
             ("Resolution", f"{data.width} &times; {data.height}", "pixels per frame"),
             ("Movie", _duration(data.frames / data.fps),
              f"{_e(data.movie)} &middot; H.264 &middot; {_size(data.movie_bytes)}")]
    render = data.render
    if render is not None:
        efficiency = ("&ndash;" if render.efficiency is None
                      else f"{render.efficiency:.2f}")
        cards.append(("Render efficiency", efficiency,
                      f"POV-Ray {render.cpu_seconds:.1f} CPU-s / ({render.wall_seconds:.1f} s "
                      f"&times; {render.cores} core{'s' if render.cores > 1 else ''})"
                      + (f" &middot; {_e(render.where)}" if render.where else "")))
        cards.append(("POV-Ray per frame", f"{render.cpu_seconds / max(render.frames, 1):.2f} s",
                      f"CPU, mean of {render.frames} frames rendered last"))
    if data.locus_resolution:
        cards.append(("Locus", f"{data.locus_resolution} &times; {data.locus_resolution}",
                      f"cells per segment &middot; {len(data.segments)} "
                      f"segment{'s' if len(data.segments) > 1 else ''}"))
    return "".join(f'<div class="figure"><div class="label">{label}</div>'
                   f'<div class="value">{value}</div><div class="note">{note}</div></div>'
                   for label, value, note in cards)


def _keyframe_cards(data: ReportData) -> str:
    cards = []
    for k, key in enumerate(data.keyframes):
        source = f'<div class="note">{_e(key.source)}</div>' if key.source else ""
        hold = f" &middot; held {key.hold} frames" if key.hold > 1 else ""
        cards.append(
            f'<figure class="keyframe"><img src="{key.image_uri}" alt="attractor of '
            f'{_e(key.name)}" width="240" height="240"><figcaption><strong>K{k} '
            f'{_e(key.name)}</strong><div class="note">{key.maps} maps{hold}</div>{source}'
            f'<button type="button" class="goto" data-frame="{key.frame}">frame {key.frame}'
            f'</button></figcaption></figure>')
    return "".join(cards)


def _page_data(data: ReportData) -> str:
    """The JSON the script reads: the film's timing and every frame of the path."""
    points = []
    for k in range(data.frames):
        clearance = float(data.path_clearance[k])
        points.append([k, int(data.path_segment[k]), round(float(data.path_u[k]), 6),
                       round(float(data.path_v[k]), 6), bool(data.path_connected[k]),
                       None if math.isinf(clearance) else round(clearance, 6)])
    document = {"frames": data.frames, "fps": data.fps, "pattern": data.frame_pattern,
                "segments": len(data.segments), "path": points,
                "titles": [f"{s.start} \u2192 {s.end}" for s in data.segments]}
    # Inside <script>, "</" would end the element: JSON may spell "<" as \u003c.
    return json.dumps(document, separators=(",", ":")).replace("<", "\\u003c")


def report_html(data: ReportData) -> str:
    """The whole page as one string of HTML."""
    first_frame = quote(data.frame_pattern.format(0))
    loci = "".join(
        f'<figure class="card segment"><figcaption><h3>Segment {k + 1}: {_e(s.start)} '
        f'&rarr; {_e(s.end)}</h3></figcaption>{_locus_svg(k, s, data)}'
        f'<p class="caption">{_segment_caption(k, s, data)}</p></figure>'
        for k, s in enumerate(data.segments))
    contact = (f'<section class="card"><h2>Contact sheet</h2><a href="{quote(data.contact)}">'
               f'<img class="contact" id="contact" src="{quote(data.contact)}" '
               f'alt="contact sheet of {_e(data.name)}"></a></section>' if data.contact else "")
    description = f'<p class="description">{_e(data.description)}</p>' if data.description else ""
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{_e(data.name)}: fractal metamorphosis</title>
<style>{_STYLE}</style>
</head>
<body>
<header class="top">
  <div class="wrap">
    <h1>{_e(data.name)}</h1>
    {description}
    <ul class="facts">{_facts(data)}</ul>
  </div>
</header>
<main class="wrap">
  <section class="film">
    <div class="card movie-card">
      <video id="movie" controls loop muted playsinline preload="auto" width="{data.width}"
             height="{data.height}" poster="{first_frame}">
        <source src="{quote(data.movie)}" type="video/mp4">
      </video>
      <p class="video-problem" id="video-problem" hidden>This browser cannot play
        <a href="{quote(data.movie)}">{_e(data.movie)}</a> (H.264); open it with a video
        player.</p>
    </div>
    <aside class="card inspector" id="inspector">
      <div class="inspector-head"><h2>Frame <span id="frame-number">0</span></h2>
        <span class="badge" id="frame-state">connected</span></div>
      <img id="frame-image" src="{first_frame}" width="{data.width}" height="{data.height}"
           alt="the current frame">
      <dl class="readout">
        <div><dt>segment</dt><dd id="frame-segment"></dd></div>
        <div><dt>(u, v)</dt><dd id="frame-uv"></dd></div>
        <div><dt>clearance</dt><dd id="frame-clearance"></dd></div>
        <div><dt>time</dt><dd id="frame-time"></dd></div>
      </dl>
      <div class="stepper">
        <button type="button" id="previous-frame" aria-label="previous frame">&larr;</button>
        <input type="range" id="frame-slider" min="0" max="{data.frames - 1}" value="0"
               aria-label="frame">
        <button type="button" id="next-frame" aria-label="next frame">&rarr;</button>
      </div>
    </aside>
  </section>

  <section class="card">
    <h2>Connectedness loci and the path</h2>
    <p class="hint">Each segment's (u, v) plane: <span class="swatch on"></span> the attractor
      is connected, <span class="swatch off"></span> it falls apart. A dot is a frame
      (<span class="dot on"></span> connected, <span class="dot off"></span> not); the ring is
      the next keyframe. Hover near a dot to see its frame, click to go there in the movie;
      <kbd>&larr;</kbd> <kbd>&rarr;</kbd> step.</p>
    <div class="loci">{loci}</div>
  </section>

  <section class="card">
    <h2>Keyframes</h2>
    <div class="keyframes">{_keyframe_cards(data)}</div>
  </section>

  {contact}

  <section class="card">
    <h2>Figures</h2>
    <div class="figures">{_figures(data)}</div>
    <h3>Stage wall times <span class="muted">(each stage's last run)</span></h3>
    {_stage_rows(data)}
  </section>

  <section class="card">
    <h2>Config <span class="muted">{_e(data.config_file)}</span></h2>
    <pre class="config" id="config-text"><code>{_highlight_yaml(data.config_text)}</code></pre>
  </section>
</main>
<div class="tooltip" id="tooltip" hidden>
  <img id="tooltip-image" alt="" width="{data.width}" height="{data.height}">
  <div class="tooltip-text" id="tooltip-text"></div>
</div>
<script type="application/json" id="report-data">{_page_data(data)}</script>
<script>{_SCRIPT}</script>
</body>
</html>
"""


_STYLE = """
:root { --ink: #1c2430; --muted: #6a7380; --line: #dde1e7; --paper: #ffffff;
  --ground: #eef1f5; --accent: #e76f24; --on: __ON__; --off: __OFF__; --dot: #17324d;
  --bad: #c8302b; }
* { box-sizing: border-box; }
body { margin: 0; background: var(--ground); color: var(--ink);
  font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; }
.wrap { max-width: 1240px; margin: 0 auto; padding: 0 20px; }
header.top { background: linear-gradient(120deg, #14213d, #23406b); color: #fff;
  padding: 22px 0 18px; margin-bottom: 20px; }
header.top h1 { margin: 0; font-size: 30px; letter-spacing: 0.01em; }
.description { margin: 4px 0 10px; color: #d4dcea; max-width: 60em; }
.facts { list-style: none; display: flex; flex-wrap: wrap; gap: 8px; padding: 0; margin: 8px 0 0; }
.facts li { background: rgba(255, 255, 255, 0.14); border-radius: 999px; padding: 3px 12px;
  font-size: 13px; }
.card { background: var(--paper); border-radius: 12px; padding: 16px 18px;
  box-shadow: 0 1px 2px rgba(20, 33, 61, 0.08), 0 4px 14px rgba(20, 33, 61, 0.05);
  margin-bottom: 20px; }
h2 { font-size: 18px; margin: 0 0 10px; }
h3 { font-size: 15px; margin: 0 0 6px; }
.muted, .note, .caption, .hint { color: var(--muted); font-weight: normal; }
.note { font-size: 13px; }
.film { display: grid; grid-template-columns: minmax(0, 3fr) minmax(300px, 2fr); gap: 20px;
  align-items: start; }
.movie-card { padding: 10px; background: #0d1424; margin-bottom: 0; }
video { display: block; width: 100%; height: auto; border-radius: 6px; background: #000; }
.video-problem { color: #fff; }
.video-problem a { color: #ffd2b3; }
.inspector { margin-bottom: 0; }
.inspector-head { display: flex; align-items: center; justify-content: space-between; }
.inspector-head h2 { margin: 0 0 8px; }
#frame-image { display: block; width: 100%; height: auto; border-radius: 6px;
  background: #0d1424; }
.badge { font-size: 12px; font-weight: 600; padding: 2px 10px; border-radius: 999px;
  background: var(--on); color: #fff; }
.badge.off { background: var(--bad); }
.readout { display: grid; grid-template-columns: 1fr 1fr; gap: 6px 16px; margin: 12px 0; }
.readout div { display: flex; flex-direction: column; }
.readout dt { font-size: 12px; color: var(--muted); text-transform: uppercase;
  letter-spacing: 0.04em; }
.readout dd { margin: 0; font-variant-numeric: tabular-nums; font-weight: 600; }
.stepper { display: flex; gap: 8px; align-items: center; }
.stepper input { flex: 1; accent-color: var(--accent); }
button { font: inherit; border: 1px solid var(--line); background: #f7f8fa; border-radius: 8px;
  padding: 2px 12px; cursor: pointer; color: var(--ink); }
button:hover { border-color: var(--accent); }
.loci { display: grid; grid-template-columns: repeat(auto-fill, minmax(300px, 1fr)); gap: 16px; }
.segment { margin: 0; padding: 10px 10px 4px; box-shadow: none; border: 1px solid var(--line); }
.segment h3 { font-size: 14px; }
.caption { font-size: 12.5px; margin: 2px 0 6px; }
.warn { color: var(--bad); font-weight: 600; }
svg.locus { display: block; width: 100%; height: auto; cursor: crosshair; user-select: none; }
.cells-on { fill: var(--on); }
.cells-off { fill: var(--off); shape-rendering: crispEdges; }
rect.frame { fill: none; stroke: #4a5563; stroke-width: 2; }
.tick { stroke: #4a5563; stroke-width: 3; }
.tick-label { font-size: 40px; fill: #4a5563; }
.axis-title { font-size: 42px; fill: #2c3440; }
.route-halo { fill: none; stroke: rgba(255, 255, 255, 0.85); stroke-width: 14;
  stroke-linejoin: round; stroke-linecap: round; }
.route { fill: none; stroke: var(--dot); stroke-width: 5; stroke-linejoin: round;
  stroke-linecap: round; }
.point { fill: var(--dot); stroke: #fff; stroke-width: 4; }
.point.off { fill: var(--bad); }
.end { fill: #fff; stroke: var(--dot); stroke-width: 6; }
.hover-ring { fill: none; stroke: #fff; stroke-width: 8; pointer-events: none; }
.now-ring { fill: none; stroke: var(--accent); stroke-width: 9; pointer-events: none; }
.swatch, .dot { display: inline-block; width: 12px; height: 12px; vertical-align: -1px;
  border-radius: 2px; }
.swatch.on { background: var(--on); } .swatch.off { background: var(--off); }
.dot { border-radius: 50%; background: var(--dot); } .dot.off { background: var(--bad); }
kbd { border: 1px solid var(--line); border-bottom-width: 2px; border-radius: 4px;
  padding: 0 5px; font-size: 12px; background: #f7f8fa; }
.keyframes { display: flex; flex-wrap: wrap; gap: 16px; }
.keyframe { margin: 0; width: 240px; }
.keyframe img { display: block; width: 240px; height: 240px; border: 1px solid var(--line);
  border-radius: 8px; }
.keyframe figcaption { margin-top: 6px; }
.keyframe .goto { margin-top: 6px; font-size: 13px; }
img.contact { display: block; max-width: 100%; height: auto; border-radius: 6px; }
.figures { display: grid; grid-template-columns: repeat(auto-fill, minmax(190px, 1fr));
  gap: 12px; margin-bottom: 18px; }
.figure { border: 1px solid var(--line); border-radius: 10px; padding: 10px 12px; }
.figure .label { font-size: 12px; color: var(--muted); text-transform: uppercase;
  letter-spacing: 0.04em; }
.figure .value { font-size: 22px; font-weight: 650; font-variant-numeric: tabular-nums;
  overflow-wrap: anywhere; }
table.stages { border-collapse: collapse; width: 100%; max-width: 720px; }
table.stages th, table.stages td { padding: 4px 10px 4px 0; text-align: left;
  border-bottom: 1px solid var(--line); font-weight: normal; }
table.stages thead th { font-size: 12px; color: var(--muted); text-transform: uppercase; }
table.stages tfoot th, table.stages tfoot td { font-weight: 650; border-bottom: 0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; width: 7em; }
td.bar-cell { width: 60%; }
.bar { display: block; height: 12px; border-radius: 3px; min-width: 2px;
  background: linear-gradient(90deg, #3b6ea5, #5b8fc7); }
pre.config { background: #f7f8fa; border: 1px solid var(--line); border-radius: 8px;
  padding: 12px 14px; overflow: auto; font-size: 13px; line-height: 1.5; margin: 0; }
pre.config .k { color: #1d4f91; } pre.config .c { color: #8a929c; font-style: italic; }
.tooltip { position: fixed; z-index: 10; pointer-events: none; background: #0d1424;
  color: #fff; border-radius: 8px; padding: 6px; width: 212px;
  box-shadow: 0 6px 20px rgba(0, 0, 0, 0.3); font-size: 12.5px; }
.tooltip img { display: block; width: 200px; height: auto; border-radius: 4px; }
.tooltip-text { padding: 5px 3px 1px; font-variant-numeric: tabular-nums; }
.tooltip .bad { color: #ff8c85; }
@media (max-width: 860px) { .film { grid-template-columns: 1fr; } }
""".replace("__ON__", CONNECTED_COLOUR).replace("__OFF__", DISCONNECTED_COLOUR)


_SCRIPT = r"""
"use strict";
(() => {
  const data = JSON.parse(document.getElementById("report-data").textContent);
  const video = document.getElementById("movie");
  const $ = (id) => document.getElementById(id);
  const points = data.path.map(([frame, segment, u, v, connected, clearance]) =>
    ({frame, segment, u, v, connected, clearance, x: u * 1000, y: (1 - v) * 1000}));
  const pad = (k) => String(k).padStart(4, "0");
  const frameSrc = (k) => data.pattern.replace("{:04d}", pad(k));
  const fmt = (x) => x.toFixed(4);
  const clearanceText = (p) => p.clearance === null ? "\u221e (no disconnected cell)"
                                                    : p.clearance.toFixed(4);
  const frameOfTime = (t) =>
    Math.min(data.frames - 1, Math.max(0, Math.floor(t * data.fps + 1e-3)));
  let current = -1;

  // The current frame: the inspector, the slider and the ring on its segment's locus.
  function show(k) {
    k = Math.min(data.frames - 1, Math.max(0, k));
    if (k === current) return;
    current = k;
    const p = points[k];
    $("frame-number").textContent = k;
    $("frame-image").src = frameSrc(k);
    $("frame-image").alt = "frame " + k;
    $("frame-segment").textContent = (p.segment + 1) + " of " + data.segments;
    $("frame-segment").title = data.titles[p.segment];
    $("frame-uv").textContent = "(" + fmt(p.u) + ", " + fmt(p.v) + ")";
    $("frame-clearance").textContent = clearanceText(p);
    $("frame-time").textContent = (k / data.fps).toFixed(2) + " s";
    const state = $("frame-state");
    state.textContent = p.connected ? "connected" : "disconnected";
    state.classList.toggle("off", !p.connected);
    $("frame-slider").value = k;
    for (const svg of document.querySelectorAll("svg.locus")) {
      const ring = svg.querySelector(".now-ring");
      const here = Number(svg.dataset.segment) === p.segment;
      ring.setAttribute("cx", here ? p.x : -9999);
      ring.setAttribute("cy", here ? p.y : -9999);
    }
    document.body.dataset.frame = k;
  }

  // Make frame k current and scrub the movie to the middle of it.
  function select(k) {
    k = Math.min(data.frames - 1, Math.max(0, k));
    show(k);
    if (!video.paused) video.pause();
    const t = (k + 0.5) / data.fps;
    if (Math.abs(video.currentTime - t) > 0.25 / data.fps) video.currentTime = t;
  }

  // The movie leads while it plays or is scrubbed by its own controls.
  const follow = () => show(frameOfTime(video.currentTime));
  video.addEventListener("seeked", follow);
  video.addEventListener("timeupdate", follow);
  if ("requestVideoFrameCallback" in video) {
    const onFrame = (now, meta) => {
      show(frameOfTime(meta.mediaTime));
      video.requestVideoFrameCallback(onFrame);
    };
    video.requestVideoFrameCallback(onFrame);
  }
  video.addEventListener("error", () => { $("video-problem").hidden = false; }, true);

  // Hovering: the nearest frame of the segment within reach, in a tooltip by the cursor.
  const tooltip = $("tooltip");
  function nearest(svg, event) {
    const matrix = svg.getScreenCTM();
    if (!matrix) return null;
    const at = new DOMPoint(event.clientX, event.clientY).matrixTransform(matrix.inverse());
    const reach = 18 / matrix.a;          // 18 screen pixels, in the SVG's units
    const segment = Number(svg.dataset.segment);
    let best = null, bestDistance = reach;
    for (const p of points) {
      if (p.segment !== segment) continue;
      const d = Math.hypot(p.x - at.x, p.y - at.y);
      if (d <= bestDistance) { best = p; bestDistance = d; }
    }
    return best;
  }
  function hover(svg, p, event) {
    const ring = svg.querySelector(".hover-ring");
    if (!p) {
      ring.setAttribute("cx", -9999);
      tooltip.hidden = true;
      return;
    }
    ring.setAttribute("cx", p.x);
    ring.setAttribute("cy", p.y);
    $("tooltip-image").src = frameSrc(p.frame);
    $("tooltip-text").innerHTML =
      "<b>frame " + p.frame + "</b> \u00b7 " + (p.frame / data.fps).toFixed(2) + " s<br>" +
      "(u, v) = (" + fmt(p.u) + ", " + fmt(p.v) + ")<br>" +
      (p.connected ? "connected" : "<span class=\"bad\">disconnected</span>") +
      " \u00b7 clearance " + (p.clearance === null ? "\u221e" : p.clearance.toFixed(4));
    tooltip.dataset.frame = p.frame;
    tooltip.hidden = false;
    const w = tooltip.offsetWidth, h = tooltip.offsetHeight;
    let left = event.clientX + 16, top = event.clientY + 16;
    if (left + w > window.innerWidth - 8) left = event.clientX - w - 16;
    if (top + h > window.innerHeight - 8) top = event.clientY - h - 16;
    tooltip.style.left = Math.max(8, left) + "px";
    tooltip.style.top = Math.max(8, top) + "px";
  }
  for (const svg of document.querySelectorAll("svg.locus")) {
    svg.addEventListener("mousemove", (event) => hover(svg, nearest(svg, event), event));
    svg.addEventListener("mouseleave", (event) => hover(svg, null, event));
    svg.addEventListener("click", (event) => {
      const p = nearest(svg, event);
      if (p) select(p.frame);
    });
  }

  $("frame-slider").addEventListener("input", (event) => select(Number(event.target.value)));
  $("previous-frame").addEventListener("click", () => select(current - 1));
  $("next-frame").addEventListener("click", () => select(current + 1));
  for (const button of document.querySelectorAll("button.goto")) {
    button.addEventListener("click", () => {
      select(Number(button.dataset.frame));
      video.scrollIntoView({behavior: "smooth", block: "center"});
    });
  }
  document.addEventListener("keydown", (event) => {
    const tag = event.target.tagName;
    if (tag === "INPUT" || tag === "VIDEO" || event.altKey || event.ctrlKey || event.metaKey) return;
    if (event.key === "ArrowRight") { select(current + 1); event.preventDefault(); }
    if (event.key === "ArrowLeft") { select(current - 1); event.preventDefault(); }
  });
  show(0);
})();
"""
