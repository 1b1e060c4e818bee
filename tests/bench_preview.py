"""The density preview against flam3: cost per frame, side by side, and the default preview.

1. The Sierpinski triangle (configs/ifs/sierpinski.yaml) at 480 x 360, 50 samples per pixel,
   by ``flam3-render`` (Debian's ``flam3-utils``, installed here when missing and root) and by
   ``pipeline.scene.flame.render_density``, process start included for both: flam3-render is
   one process per frame; ours is a fresh ``python -c`` that imports the renderer, reads the
   IFS file, renders and writes the PNG (one frame, and 24 frames in one process, whose wall
   time is divided by 24), and the per-frame cost inside a process that has started.  flam3
   runs on one thread (``nthreads=1``), as ours does: figures per core; its figure on every
   core is printed beside.  Each figure is the wall time of the best of ``REPEATS`` runs,
   with the CPU time it used beside it (which other work on the machine inflates less).
2. The renderer's share of ``make preview`` on the default config: every frame of its path
   (``ifs/frame_NNNN.yaml`` of the path stage) at the config's 480 x 270, framed once for the
   film, rendered and written, in one process and on every core (goal: the whole preview
   within 10 s).

The same picture for both renderers: the genome uses flam3's ``linear`` variation with each
map's coefficients (flam3's ``coefs`` are c00 c01 c10 c11 c20 c21 with x' = c00 x + c10 y + c20
and y' = c01 x + c11 y + c21, that is ``a c b d e f`` in the IFS files' ``a b c d e f``), its y
axis turned over (flam3's image rows grow with y: each map is conjugated by y -> -y, which
negates b, c and f), and its world scaled so that the picture's area is one square unit,
which makes flam3's log-density constants k1 = brightness * 268 / 256 and
k2 = oversample^2 / (area * quality) exactly ours (brightness divided by 268 / 256).  The
colours: flam3 blends a palette index per map along the orbit at colour speed 1/2, ours blends
the maps' RGB colours; with a palette that is a straight line in RGB and the maps at indices
k / (N - 1) the two are the same blend.  flam3 keeps its own defaults otherwise (oversample 1,
spatial filter 0.5, density estimation of radius 9); the line "DE off" has the estimator off,
as ours is by default.  The images are written to ``output/bench-preview/``: ``ours.png``,
``flam3-de-off.png``, ``flam3.png`` (its defaults) and ``side-by-side.png`` (the three, in that
order).

Run alone: ``.venv/bin/python -m tests.bench_preview``; ``tests/bench.py`` calls
``bench_preview``.
"""

from __future__ import annotations

import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
OUTPUT = REPO / "output" / "bench-preview"
IFS_FILE = REPO / "configs" / "ifs" / "sierpinski.yaml"
WIDTH, HEIGHT, SAMPLES = 480, 360, 50
FRAMES_IN_ONE_PROCESS = 24
REPEATS = 3
GOAL_PREVIEW_SECONDS = 10.0
# The two ends of the palette, and the renderers' shared tone (flam3's defaults).
PALETTE_START, PALETTE_END = (0.95, 0.35, 0.20), (0.20, 0.45, 0.95)
BRIGHTNESS, GAMMA = 4.0, 4.0
FLAM3_K1 = 268.0 / 256.0

# One fresh process: import, read the IFS, render FRAMES frames, write each PNG.
_OURS = """
import sys
import numpy as np
from pipeline.formats.ifs_file import load_ifs
from pipeline.formats.images import write_image
from pipeline.scene.flame import render_density
ifs = load_ifs(sys.argv[1])
bounds = [float(x) for x in sys.argv[2].split(",")]
colours = np.array([[float(x) for x in row.split(",")] for row in sys.argv[3].split(";")])
for frame in range(int(sys.argv[5])):
    image = render_density(ifs, width={width}, height={height}, bounds=bounds,
                           samples_per_pixel={samples}, seed=1, colours=colours,
                           brightness={brightness}, gamma={gamma})
    write_image(sys.argv[4].replace("NNNN", f"{{frame:04d}}"), image)
"""


_LOAD_LOOPS = ("from pipeline.maths import splat; "
               "from pipeline.maths.ifs import load_compiled_chaos_game; "
               "load_compiled_chaos_game(); splat.load()")


def palette_colours(n_maps: int) -> tuple[np.ndarray, np.ndarray]:
    """Each map's palette index k / (N - 1) and its colour on the straight palette."""
    index = np.linspace(0.0, 1.0, n_maps) if n_maps > 1 else np.zeros(1)
    start, end = np.array(PALETTE_START), np.array(PALETTE_END)
    return index, start + index[:, None] * (end - start)


def flam3_genome(ifs, bounds, *, width: int, height: int, quality: float,
                 estimator: float | None = None) -> str:
    """A flam3 genome (XML) of a 2-D affine IFS that draws the picture ``render_density`` draws
    of ``bounds`` (see the module's notes on coefficients, y axis, scale and colours)."""
    if ifs.dimension != 2:
        raise ValueError("flam3 draws 2-D IFS only")
    x_min, y_min, x_max, y_max = bounds
    ours_per_unit = width / (x_max - x_min)
    flam3_per_unit = math.sqrt(width * height)        # one square unit of picture
    scale = ours_per_unit / flam3_per_unit            # our units -> flam3's
    index, _ = palette_colours(ifs.n_maps)
    number = lambda value: f"{float(value):.17g}"
    xforms = []
    for k in range(ifs.n_maps):
        (a, b), (c, d) = ifs.linear[k]
        e, f = ifs.translation[k] * scale
        coefs = " ".join(number(v) for v in (a, -c, -b, d, e, -f))
        xforms.append(f'  <xform weight="{number(ifs.weights[k])}" color="{number(index[k])}" '
                      f'color_speed="0.5" linear="1" coefs="{coefs}"/>')
    start, end = np.array(PALETTE_START), np.array(PALETTE_END)
    palette = [f'  <color index="{i}" rgb="'
               + " ".join(f"{255 * v:.6g}" for v in start + i / 255 * (end - start)) + '"/>'
               for i in range(256)]
    centre_x, centre_y = 0.5 * (x_min + x_max) * scale, -0.5 * (y_min + y_max) * scale
    de = "" if estimator is None else f' estimator_radius="{number(estimator)}"'
    return "\n".join([
        f'<flame name="{ifs.name}" size="{width} {height}" center="{number(centre_x)} '
        f'{number(centre_y)}" scale="{number(flam3_per_unit)}" quality="{number(quality)}" '
        f'brightness="{number(BRIGHTNESS / FLAM3_K1)}" gamma="{number(GAMMA)}" vibrancy="1" '
        f'background="0 0 0"{de}>', *xforms, *palette, "</flame>", ""])


def ensure_flam3() -> str | None:
    """The path of flam3-render, installing Debian's flam3-utils when missing and root; None
    (with the command printed) when it cannot be had."""
    found = shutil.which("flam3-render")
    if found:
        return found
    command = ["apt-get", "install", "-y", "flam3-utils"]
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        print(f"- flam3-render is missing: run `sudo {' '.join(command)}`; flam3 skipped")
        return None
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    environment = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    if subprocess.run(command, env=environment, **quiet).returncode != 0:
        subprocess.run(["apt-get", "update"], env=environment, **quiet)
        subprocess.run(command, env=environment, **quiet)
    found = shutil.which("flam3-render")
    if not found:
        print(f"- `{' '.join(command)}` did not install flam3-render; flam3 skipped")
    return found


def children_cpu() -> float:
    """CPU seconds (user and system) of this process's finished children so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def best_run(command: list[str], *, env: dict | None = None,
             cwd: Path | None = None) -> tuple[float, float]:
    """Wall and CPU seconds of the fastest of REPEATS runs of ``command``, process start
    included.  The CPU time is what the run costs whatever else the machine is doing."""
    best = (math.inf, math.inf)
    for _ in range(REPEATS):
        started, cpu = time.perf_counter(), children_cpu()
        subprocess.run(command, env=env, cwd=cwd, check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        best = min(best, (time.perf_counter() - started, children_cpu() - cpu))
    return best


def flam3_run(flam3: str, genome: Path, folder: Path, prefix: str, *,
              threads: int) -> tuple[float, float, Path]:
    env = {**os.environ, "in": str(genome), "prefix": prefix, "format": "png",
           "nthreads": str(threads), "isaac_seed": "1", "seed": "1", "verbose": "0"}
    wall, cpu = best_run([flam3], env=env, cwd=folder)
    return wall, cpu, next(folder.glob(f"{prefix}*.png"))


def ours_command(bounds, colours, image: Path, frames: int) -> list[str]:
    code = _OURS.format(width=WIDTH, height=HEIGHT, samples=SAMPLES, brightness=BRIGHTNESS,
                        gamma=GAMMA)
    return [sys.executable, "-c", code, str(IFS_FILE), ",".join(f"{b:.17g}" for b in bounds),
            ";".join(",".join(f"{c:.17g}" for c in row) for row in colours), str(image),
            str(frames)]


def bench_side_by_side() -> None:
    from pipeline.formats.ifs_file import load_ifs
    from pipeline.formats.images import read_image, write_image
    from pipeline.scene.flame import film_bounds, picture_box, render_density
    print(f"\n## Density preview against flam3-render: {IFS_FILE.stem}, {WIDTH} x {HEIGHT}, "
          f"{SAMPLES} samples per pixel, one core each, process start included "
          "(goal: ours <= flam3's frame)")
    ifs = load_ifs(IFS_FILE)
    bounds = film_bounds(picture_box(ifs)[None], width=WIDTH, height=HEIGHT)
    _, colours = palette_colours(ifs.n_maps)
    OUTPUT.mkdir(parents=True, exist_ok=True)
    flam3 = ensure_flam3()
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        reference = None
        if flam3:
            runs = (("flam3-render (defaults, DE radius 9)", None, 1, "flam3.png"),
                    ("flam3-render, DE off", 0.0, 1, "flam3-de-off.png"),
                    ("flam3-render, every core", None, 0, None))
            for number, (label, estimator, threads, keep) in enumerate(runs):
                genome = folder / f"genome-{number}.flam3"
                genome.write_text(flam3_genome(ifs, bounds, width=WIDTH, height=HEIGHT,
                                               quality=SAMPLES, estimator=estimator))
                seconds, cpu, image = flam3_run(flam3, genome, folder, f"flam3-{number}.",
                                                threads=threads)
                threads_text = "1 thread" if threads == 1 else f"{os.cpu_count()} threads"
                print(f"- {label:<38} {seconds:6.3f} s a frame (CPU {cpu:.3f} s, "
                      f"{threads_text})")
                reference = seconds if reference is None else reference
                if keep:
                    shutil.copyfile(image, OUTPUT / keep)
        # Once untimed: numba's cache is filled if this checkout has none yet.
        subprocess.run(ours_command(bounds, colours, folder / "warm-NNNN.png", 1), cwd=REPO,
                       check=True)
        one = best_run(ours_command(bounds, colours, folder / "one-NNNN.png", 1), cwd=REPO)
        many = best_run(ours_command(bounds, colours, folder / "many-NNNN.png",
                                     FRAMES_IN_ONE_PROCESS), cwd=REPO)
        many = (many[0] / FRAMES_IN_ONE_PROCESS, many[1] / FRAMES_IN_ONE_PROCESS)
        shutil.copyfile(folder / "one-0000.png", OUTPUT / "ours.png")
    # In this process, once started: render and write, frame after frame.
    render_density(ifs, width=WIDTH, height=HEIGHT, bounds=bounds, samples_per_pixel=SAMPLES,
                   seed=1, colours=colours)
    inside = (math.inf, math.inf)
    for _ in range(REPEATS):
        started, cpu = time.perf_counter(), time.process_time()
        image = render_density(ifs, width=WIDTH, height=HEIGHT, bounds=bounds,
                               samples_per_pixel=SAMPLES, seed=1, colours=colours,
                               brightness=BRIGHTNESS, gamma=GAMMA)
        write_image(OUTPUT / "ours-in-process.png", image)
        inside = min(inside, (time.perf_counter() - started, time.process_time() - cpu))
    rows = [("ours, a fresh process, 1 frame", one),
            (f"ours, a fresh process, {FRAMES_IN_ONE_PROCESS} frames", many),
            ("ours, in a started process", inside)]
    for label, (seconds, cpu) in rows:
        versus = ""
        if reference:
            ok = "ok" if seconds <= reference else "SLOW"
            versus = f"  {seconds / reference:4.2f} x flam3's  [{ok}]"
        print(f"- {label:<38} {seconds:6.3f} s a frame (CPU {cpu:.3f} s){versus}")
    bare = best_run([sys.executable, "-c", "import numpy"], cwd=REPO)[0]
    loops = best_run([sys.executable, "-c", _LOAD_LOOPS], cwd=REPO)[0] - bare
    from pipeline.maths import native
    how = ("loading the loops compiled ahead of time" if native.load() is not None
           else "numba with the compiled loops")
    print(f"  (of a fresh process, {bare:.2f} s is Python with numpy and {loops:.2f} s {how}, "
          "which a film's process pays once)")
    ours = read_image(OUTPUT / "ours.png")[..., :3]
    if reference:
        plain, default = (read_image(OUTPUT / name)[..., :3]
                          for name in ("flam3-de-off.png", "flam3.png"))
        write_image(OUTPUT / "side-by-side.png", np.concatenate([ours, plain, default], axis=1))
        lit = lambda image: float((image.max(axis=2) > 0.05).mean())
        print(f"- tone: mean value {ours.mean():.3f}, flam3 {plain.mean():.3f} with DE off and "
              f"{default.mean():.3f} with it; lit pixels {lit(ours):.1%}, flam3 "
              f"{lit(plain):.1%} and {lit(default):.1%}")
        print(f"- images in {OUTPUT}: ours.png, flam3-de-off.png, flam3.png and "
              "side-by-side.png (in that order)")


def _render_frames(share: np.ndarray, files: list[Path], bounds: np.ndarray, folder: Path,
                   width: int, height: int, samples: float, seed: int) -> None:
    from pipeline.formats.ifs_file import load_ifs
    from pipeline.formats.images import write_image
    from pipeline.scene.flame import render_density
    for k in share:
        image = render_density(load_ifs(files[k]), width=width, height=height, bounds=bounds,
                               samples_per_pixel=samples, seed=seed)
        write_image(folder / f"frame_{k:04d}.png", image)


def bench_default_preview(name: str = "cloud.yaml") -> None:
    from pipeline.engine.runner import Pipeline
    from pipeline.formats.config import load_config
    from pipeline.formats.ifs_file import load_ifs
    from pipeline.maths import splat
    from pipeline.maths.ifs import load_compiled_chaos_game
    from pipeline.maths.parallel import interleaved_map, usable_cores
    from pipeline.scene.flame import film_bounds, picture_box
    config = load_config(name)
    width, height = config.render.width, config.render.height
    cores = usable_cores()
    print(f"\n## The renderer's share of make preview on configs/{name}: {config.frames} frames, "
          f"{width} x {height}, rendered and written (goal: the whole preview "
          f"<= {GOAL_PREVIEW_SECONDS:.0f} s)")
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        started, cpu = time.perf_counter(), time.process_time() + children_cpu()
        Pipeline(config, folder / "out", quiet=True).update("path")
        path_seconds = time.perf_counter() - started
        path_cpu = time.process_time() + children_cpu() - cpu
        files = sorted((folder / "out" / config.name).rglob("ifs/frame_*.yaml"))
        if len(files) != config.frames:
            print(f"- the path stage wrote {len(files)} frame IFS files, not {config.frames}: "
                  "skipped")
            return
        started = time.perf_counter()
        boxes = np.array([picture_box(load_ifs(f), seed=config.seed) for f in files])
        bounds = film_bounds(boxes, width=width, height=height)
        framing_seconds = time.perf_counter() - started
        print(f"- locus and path (shared with the POV-Ray film): {path_seconds:.1f} s (CPU "
              f"{path_cpu:.1f} s); framing from every frame's picture box: "
              f"{framing_seconds:.2f} s")
        load_compiled_chaos_game()     # before the workers fork, as the points stage does
        splat.load()
        for workers, samples in sorted({(1, SAMPLES), (cores, SAMPLES), (cores, SAMPLES / 2)}):
            frames = folder / f"frames-{workers}-{samples:g}"
            frames.mkdir()
            started, cpu = time.perf_counter(), time.process_time() + children_cpu()
            interleaved_map(_render_frames, len(files), files, bounds, frames, width, height,
                            samples, config.seed, workers=workers)
            seconds = time.perf_counter() - started
            cpu = time.process_time() + children_cpu() - cpu
            total = path_seconds + framing_seconds + seconds
            ok = "ok" if total <= GOAL_PREVIEW_SECONDS else "SLOW"
            print(f"- {samples:g} samples per pixel, {workers} process"
                  f"{'es' if workers > 1 else ''}: {seconds:.1f} s ({seconds / config.frames:.3f}"
                  f" s a frame, CPU {cpu / config.frames:.3f} s); with locus, path and framing "
                  f"{total:.1f} s  [{ok} vs {GOAL_PREVIEW_SECONDS:.0f} s, before ffmpeg]")


def bench_preview() -> None:
    if hasattr(os, "getloadavg"):
        # Other work on the machine slows both renderers, and the runs on every core most.
        print(f"\n(load average before the preview benchmark: {os.getloadavg()[0]:.2f} on "
              f"{os.cpu_count()} cores)")
    bench_side_by_side()
    bench_default_preview()
    bench_whole_preview()


def bench_whole_preview(name: str = "cloud.yaml") -> None:
    """`python -m pipeline preview` of the default config from nothing: every stage it needs
    (correspondence, loci, path) and the preview, process start included."""
    with tempfile.TemporaryDirectory() as folder:
        started = time.time()
        subprocess.run([sys.executable, "-m", "pipeline", "preview", name, "--output", folder],
                       cwd=REPO, check=True, capture_output=True)
        seconds = time.time() - started
        timings = json.loads((Path(folder) / Path(name).stem / "timings.json").read_text())
    parts = ", ".join(f"{stage} {t:.1f} s" for stage, t in timings.items())
    print(f"- the whole preview of {name} from nothing: {seconds:.1f} s ({parts})  "
          f"[{'ok' if seconds <= 10 else 'MISSED'} vs 10 s]")


if __name__ == "__main__":
    bench_preview()
