"""`make bench`: speed and memory of the stages, printed as a report.

1. The connectedness locus: a 128 x 128 grid of a 3-map morph (dragon into Sierpinski) and of
   a 4-map morph (the four-corner square into the tree), cells per second.
2. `make movie` on the default config and on the sierpinski-tree config from nothing: wall
   time per stage, the render efficiency (POV-Ray's own CPU figures, and its processes' CPU as
   the kernel counts it), what POV-Ray reaches alone (one process per frame, animation mode),
   the least wall time any schedule could take here, the share of wall time spent outside
   POV-Ray and ffmpeg, and the peak memory of the whole process tree.
3. Render throughput: frames per minute with 1 and 2 local workers (one POV-Ray thread each)
   and with Dask on 2 local workers.
4. The largest accepted map count: a small movie of a 255-map IFS, its peak memory.

Figures depend on the machine; the report names it (cores, CPU model) and the ratios are what
carry over.
"""

from __future__ import annotations

import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import psutil

from pipeline.engine.runner import Pipeline
from pipeline.formats.config import load_config
from pipeline.formats.ifs_file import load_ifs
from pipeline.maths.ifs import IFS, default_weights
from pipeline.maths.locus import connectedness_locus
from pipeline.maths.morph import build_morph

REPO = Path(__file__).resolve().parent.parent


def machine() -> str:
    model = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} cores, {model}, {psutil.virtual_memory().total / 2**30:.0f} GiB"


def bench_locus() -> None:
    print("\n## Connectedness locus, 128 x 128, tolerance 1/200 (goal: 3 maps <= 30 s, "
          "4 maps <= 60 s)")
    square = np.array([[0.5, 0, 0, 0.5, x, y] for x in (0, 0.5) for y in (0, 0.5)])
    corners = IFS("four-corners", square[:, :4].reshape(-1, 2, 2), square[:, 4:].copy(),
                  default_weights(square[:, :4].reshape(-1, 2, 2)))
    cases = [("3 maps: terdragon -> sierpinski", load_ifs(REPO / "configs/ifs/terdragon.yaml"),
              load_ifs(REPO / "configs/ifs/sierpinski.yaml"), 30.0),
             ("4 maps: four corners -> tree", corners, load_ifs(REPO / "configs/ifs/tree.yaml"),
              60.0)]
    for label, a, b, goal in cases:
        family = build_morph(a, b)
        started = time.perf_counter()
        locus = connectedness_locus(family, resolution=128, tolerance=1 / 200)
        seconds = time.perf_counter() - started
        print(f"- {label}: {seconds:.1f} s, {locus.connected.size / seconds:.0f} cells/s, "
              f"{locus.connected.mean():.0%} connected  [{'ok' if seconds <= goal else 'SLOW'}"
              f" vs {goal:.0f} s]")


class TreeMemory:
    """Samples the summed RSS of a process and all its descendants, the machine's busy CPU
    time (``busy``: (time, busy seconds of all cores) pairs, from /proc/stat), and the CPU
    time of every POV-Ray process among the descendants (``povray``: pid -> user + system
    seconds, the last value seen; a POV-Ray spends its last 0.35 s idle before it exits, so
    the last sample holds nearly all of it).

    It reads /proc itself, one ``stat`` file a process, and only the processes that started
    after it did: psutil's walk of the tree read every process on the machine at each sample
    and took 6% of a core during a film, which came out of the film it measured."""

    _TICK = os.sysconf("SC_CLK_TCK")
    _PAGE = os.sysconf("SC_PAGE_SIZE")

    def __init__(self, pid: int):
        self.pid = pid
        self.peak = 0
        self.busy: list[tuple[float, float]] = []
        self.povray: dict[int, float] = {}
        # Processes that were there before the root: never its descendants, never read.
        self._older = {int(name) for name in os.listdir("/proc") if name.isdigit()} - {pid}
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while self.running:
            present = {int(name) for name in os.listdir("/proc") if name.isdigit()}
            self._older &= present              # a pid that is gone may come back as ours
            parents, rss, cpu, names = {}, {}, {}, {}
            for pid in present - self._older:
                try:
                    with open(f"/proc/{pid}/stat", "rb") as handle:
                        stat = handle.read()
                except OSError:
                    continue
                # "pid (comm) state ppid ...": the name may hold spaces and parentheses.
                names[pid] = stat[stat.index(b"(") + 1:stat.rindex(b")")]
                fields = stat[stat.rindex(b")") + 2:].split()
                parents[pid] = int(fields[1])
                cpu[pid] = (int(fields[11]) + int(fields[12])) / self._TICK
                rss[pid] = int(fields[21]) * self._PAGE
            if self.pid not in parents:
                return                          # the root has been reaped
            tree, frontier = {self.pid}, [self.pid]
            children: dict[int, list[int]] = {}
            for pid, parent in parents.items():
                children.setdefault(parent, []).append(pid)
            while frontier:
                for child in children.get(frontier.pop(), ()):
                    if child not in tree:
                        tree.add(child)
                        frontier.append(child)
            self.peak = max(self.peak, sum(rss[pid] for pid in tree))
            for pid in tree:
                if names[pid] == b"povray":
                    self.povray[pid] = cpu[pid]
            with open("/proc/stat", "rb") as handle:
                # cpu  user nice system idle iowait irq softirq steal (guest is in user)
                ticks = [int(x) for x in handle.readline().split()[1:9]]
            busy = sum(ticks) - ticks[3] - ticks[4]
            self.busy.append((time.time(), busy / self._TICK))
            time.sleep(0.05)

    def busy_share(self, start: float, end: float) -> float:
        """The share of all cores' time that was busy between ``start`` and ``end``."""
        inside = [(t, b) for t, b in self.busy if start <= t <= end]
        if len(inside) < 2:
            return float("nan")
        (t0, b0), (t1, b1) = inside[0], inside[-1]
        return (b1 - b0) / ((t1 - t0) * (os.cpu_count() or 1))

    def stop(self) -> int:
        self.running = False
        self.thread.join()
        return self.peak


def make(goal: str, output: Path, config: str = "cloud.yaml",
         monitor: list | None = None) -> tuple[float, int, str]:
    """Run a make goal; returns (wall seconds, peak tree RSS, stderr).  ``monitor`` receives
    the TreeMemory that watched it."""
    started = time.perf_counter()
    process = subprocess.Popen(["make", goal, f"CONFIG={config}", f"OUTPUT={output}"],
                               cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               text=True)
    memory = TreeMemory(process.pid)
    _, err = process.communicate()
    peak = memory.stop()
    if monitor is not None:
        monitor.append(memory)
    if process.returncode != 0:
        raise SystemExit(f"make {goal} failed:\n{err}")
    return time.perf_counter() - started, peak, err


def povray_figures(logs: Path) -> tuple[float, float, int]:
    """From POV-Ray's own logs: its CPU-seconds, the wall time from the first frame's start to
    the last one's end, and the frame count."""
    cpu, intervals = povray_intervals(logs)
    starts, ends = zip(*intervals)
    return cpu, max(ends) - min(starts), len(intervals)


def povray_intervals(logs: Path) -> tuple[float, list[tuple[float, float]]]:
    """POV-Ray's own CPU-seconds, and (start, end) of every frame's POV-Ray run."""
    cpu, intervals = 0.0, []
    for log in sorted(logs.glob("frame_*.log")):
        text = log.read_text()
        cpu += sum(float(x) for x in re.findall(r"([0-9.]+) CPU-seconds total", text))
        head = re.search(r"seconds ([0-9.]+) exit \d+ started ([0-9.]+)", text)
        intervals.append((float(head.group(2)), float(head.group(2)) + float(head.group(1))))
    return cpu, intervals


def frame_command(log: Path) -> tuple[list[str], str]:
    """The POV-Ray command that renders a frame alone to standard output, and its folder,
    from the frame's log (a frame rendered in a run of several has that run's command)."""
    import shlex
    head = log.read_text().splitlines()
    command = shlex.split(head[1].removeprefix("command: "))
    flags = [a for a in command[1:] if not a.startswith(("+I", "+O", "+KFI", "+KFF"))]
    return [command[0], f"+I{log.stem}.pov", "+O-"] + flags, head[2].removeprefix("cwd: ")


def povray_own_share(root: Path, frames: int = 6) -> tuple[float, float]:
    """Render a few frames again, one at a time, from the commands their logs hold, and
    compare POV-Ray's own CPU-seconds with what its processes used in all (user + system, of
    the child processes): (own, all).  The difference is POV-Ray's start-up, front end and
    output, which its figures leave out; no way of scheduling POV-Ray recovers it."""
    import resource
    own = 0.0
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    for log in sorted((root / "logs").glob("frame_*.log"))[:frames]:
        command, cwd = frame_command(log)
        done = subprocess.run(command, cwd=cwd, stdout=subprocess.DEVNULL,  # +O-: the PNG
                              stderr=subprocess.PIPE, text=True)
        own += sum(float(x) for x in re.findall(r"([0-9.]+) CPU-seconds total", done.stderr))
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def povray_alone(root: Path, processes: int, *,
                 animation: bool) -> tuple[float, float, float, bool]:
    """Render every frame of a finished film again with POV-Ray alone, nothing else working,
    from the commands its logs hold: one process per frame, ``processes`` at a time, or with
    ``animation`` POV-Ray's animation mode (+KFI/+KFF), ``processes`` long-lived processes of
    consecutive frames, each frame's scene included by its frame_number.  Returns POV-Ray's
    own CPU-seconds, its processes' CPU-seconds, the wall time, and whether every frame came
    out with the film's pixels.  The bound of what scheduling POV-Ray alone can reach."""
    from concurrent.futures import ThreadPoolExecutor

    import OpenImageIO as oiio
    logs = sorted((root / "logs").glob("frame_*.log"))
    command, cwd = frame_command(logs[0])
    scenes, flags = Path(cwd), command[3:]
    frames = len(logs)

    def run(job: tuple[list[str], Path | None]) -> tuple[float, float]:
        # One frame a process, the film's way: the PNG on standard output, written here.
        args, picture = job
        process = subprocess.Popen([command[0]] + args + flags, cwd=scenes,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        said: list[bytes] = []
        reader = threading.Thread(target=lambda: said.append(process.stderr.read()))
        reader.start()
        image = process.stdout.read()
        reader.join()
        _, _, usage = os.wait4(process.pid, 0)      # reaped here: its CPU, children's not
        if picture is not None:
            picture.write_bytes(image)
        return (sum(float(x) for x in re.findall(r"([0-9.]+) CPU-seconds total",
                                                 said[0].decode(errors="replace"))),
                usage.ru_utime + usage.ru_stime)

    with tempfile.TemporaryDirectory() as folder:
        if animation:
            driver = scenes / ".bench-animation.pov"
            driver.write_text('#include concat("frame_", str(frame_number, -4, 0), ".pov")\n')
            bounds = np.linspace(0, frames, processes + 1).round().astype(int)
            jobs = [([f"+I{driver.name}", f"+O{folder}/b{i:02d}_.png", f"+KFI{a}",
                      f"+KFF{b - 1}"], None)
                    for i, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])) if b > a]
        else:
            jobs = [([f"+Iframe_{k:04d}.pov", "+O-"], Path(folder, f"f{k:04d}.png"))
                    for k in range(frames)]
        started = time.perf_counter()
        try:
            with ThreadPoolExecutor(processes) as pool:
                figures = list(pool.map(run, jobs))
        finally:
            if animation:
                driver.unlink(missing_ok=True)
        wall = time.perf_counter() - started
        # Each job's pictures in frame order (POV-Ray pads an animation's frame numbers).
        pictures = sorted(Path(folder).glob("*.png"))
        same = len(pictures) == frames and all(
            np.array_equal(oiio.ImageBuf(str(p)).get_pixels(oiio.UINT8),
                           oiio.ImageBuf(str(root / "frames" / f"frame_{k:04d}.png"))
                           .get_pixels(oiio.UINT8)) for k, p in enumerate(pictures))
    return sum(f[0] for f in figures), sum(f[1] for f in figures), wall, same


def union_seconds(intervals: list[tuple[float, float]]) -> float:
    """How long at least one of the intervals was running."""
    total, end = 0.0, float("-inf")
    for a, b in sorted(intervals):
        if b > end:
            total += b - max(a, end)
            end = b
    return total


def bench_movie(name: str = "cloud.yaml", *, default: bool = True) -> None:
    config = load_config(name)
    cores = os.cpu_count() or 1
    goals = ("goal: <= 30 s, render efficiency >= 0.85, <= 5% outside POV-Ray and ffmpeg, "
             "< 2 GB, no-op <= 0.2 s" if default else "goal: render efficiency >= 0.85")
    print(f"\n## make movie on configs/{name} from nothing ({config.frames} frames, "
          f"{config.render.width} x {config.render.height}, {config.style}; {goals})")
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        begun, watched = time.time(), []
        wall, peak, err = make("movie", out, name, monitor=watched)
        root = out / config.name
        # What each stage reported about itself ("NAME: stage ... 1.2 s").
        for line in err.splitlines():
            match = re.match(rf"{config.name}: (\w+).*?([0-9.]+) s\b", line)
            if match and match.group(1) != "render":
                print(f"- {match.group(1):<7} {float(match.group(2)):6.1f} s  ({line.split(': ', 1)[1]})")
        cpu, intervals = povray_intervals(root / "logs")
        start, end = min(a for a, _ in intervals), max(b for _, b in intervals)
        render_wall, frames = end - start, len(intervals)
        # Render efficiency: POV-Ray's own CPU-seconds over the cores the render phase held.
        efficiency = cpu / (render_wall * cores)
        print(f"- render: POV-Ray used {cpu:.1f} CPU-s for {frames} frames in {render_wall:.1f} s "
              f"of wall on {cores} cores: efficiency {efficiency:.2f} "
              f"[{'ok' if efficiency >= 0.85 else 'LOW'} vs 0.85]")
        # What the cores did meanwhile, all processes counted (POV-Ray's own figures leave
        # out its start-up, its front end and its output, which are CPU time too).
        print(f"- the cores were {watched[0].busy_share(start, end):.0%} busy during the "
              f"render (every process counted; POV-Ray's own figures are {efficiency:.0%})")
        # The same measure with POV-Ray's CPU as the kernel counts it: every thread of its
        # processes, its front end and start-up too (sampled every 50 ms while they ran).
        counted = sum(watched[0].povray.values())
        print(f"- POV-Ray's {len(watched[0].povray)} processes used {counted:.1f} CPU-s as the "
              f"kernel counts them: by that count the render's efficiency is "
              f"{counted / (render_wall * cores):.2f}")
        own, used = povray_own_share(root)
        print(f"- POV-Ray's own figures cover {own / used:.0%} of its processes' CPU time "
              f"(6 frames again, one at a time: {own:.2f} of {used:.2f} CPU-s), the most "
              f"the efficiency above can reach")
        # The most any scheduling of POV-Ray could give, with nothing else working.
        from pipeline.engine.frames import POVRAY_PER_CORE
        used_by = {}                        # POV-Ray's processes' CPU, by way of running
        for label, processes, animation in (
                ("one process per frame", POVRAY_PER_CORE * cores, False),
                ("animation mode (+KFI/+KFF)", POVRAY_PER_CORE * cores // 2, True)):
            own, used, alone, same = povray_alone(root, processes, animation=animation)
            used_by[animation] = used
            print(f"- POV-Ray alone, every frame again with nothing else running, {label}, "
                  f"{processes} processes: efficiency {own / (alone * cores):.3f} "
                  f"[{'ok' if own / (alone * cores) >= 0.85 else 'LOW'} vs 0.85] "
                  f"({own:.1f} CPU-s in {alone:.1f} s; its figures cover {own / used:.1%}); "
                  f"the film's pixels: {'yes' if same else 'NO'}")
        if not default:
            return
        # ffmpeg's own time, as the movie stage measured it (the encode, then ffprobe's count).
        ffmpeg = float(json.loads((root / "timings.json").read_text())["ffmpeg"])
        noop, _, _ = make("movie", out, name)
        # The rest: Make, Python and process start-up, the stages before the first POV-Ray
        # starts and after ffmpeg ends, and any moment in between when no POV-Ray runs.
        outside = wall - union_seconds(intervals) - ffmpeg
        first, last = start - begun, begun + wall - end - ffmpeg
        print(f"- before the first POV-Ray starts: {first:.1f} s; with no POV-Ray running "
              f"during the render: {max(0.0, outside - first - last):.1f} s; after the last "
              f"one, besides ffmpeg: {last:.1f} s")
        print(f"- total wall {wall:6.1f} s  [{'ok' if wall <= 30 else 'SLOW'} vs 30 s]")
        # What this machine allows today: POV-Ray's processes' CPU (one a frame) packed on
        # every core with nothing else running, then ffmpeg.
        floor = used_by[False] / cores
        print(f"- the least any schedule of these POV-Ray runs could take here: their "
              f"{floor * cores:.1f} CPU-s on {cores} cores, {floor:.1f} s, and ffmpeg's "
              f"{ffmpeg:.1f} s: {floor + ffmpeg:.1f} s "
              f"[{'under' if floor + ffmpeg <= 30 else 'OVER'} 30 s]")
        print(f"- outside POV-Ray and ffmpeg ({ffmpeg:.1f} s): {outside:.1f} s = "
              f"{outside / wall:.1%} of wall [{'ok' if outside / wall <= 0.05 else 'OVER'} vs 5%]")
        print(f"- peak memory of the whole process tree: {peak / 2**20:.0f} MiB "
              f"[{'ok' if peak < 2 * 2**30 else 'OVER'} vs 2 GiB]")
        print(f"- a second make movie, nothing changed: {noop:.2f} s "
              f"[{'ok' if noop <= 0.2 else 'SLOW'} vs 0.2 s]")


def bench_scaling() -> None:
    from tests.dask_local import local_dask_cluster
    print("\n## Render throughput, one POV-Ray thread per worker (goal: 2 workers >= 1.8 x 1)")
    config = load_config("dragon-sierpinski.yaml")
    frames = list(range(24))
    with tempfile.TemporaryDirectory() as folder:
        results = {}
        for label, kwargs in (("1 local worker", {"workers": 1}),
                              ("2 local workers", {"workers": 2}),
                              ("dask, 2 workers", {"executor": "dask"})):
            pipeline = Pipeline(config, Path(folder) / label.replace(" ", "-").replace(",", ""),
                                quiet=True)
            pipeline.update("scenes")
            if kwargs.get("executor") == "dask":
                with local_dask_cluster(2) as (address, _):
                    started = time.perf_counter()
                    pipeline.update("render", frames, threads=1, address=address, **kwargs)
                    seconds = time.perf_counter() - started
            else:
                started = time.perf_counter()
                pipeline.update("render", frames, threads=1, progress=False, **kwargs)
                seconds = time.perf_counter() - started
            results[label] = len(frames) / seconds * 60
        base = results["1 local worker"]
        for label, rate in results.items():
            print(f"- {label:<16} {rate:6.1f} frames/min  ({rate / base:.2f} x)")
        ok = results["2 local workers"] / base >= 1.8
        print(f"- scaling 2 vs 1 local: {results['2 local workers'] / base:.2f} x "
              f"[{'ok' if ok else 'BELOW 1.8'}]")


def bench_many_maps() -> None:
    from pipeline.formats.ifs_file import MAX_MAPS
    print(f"\n## The largest accepted IFS: {MAX_MAPS} maps, a whole small movie "
          "(goal: completes, peak memory of the process tree < 1.5 GiB)")
    k = int(np.ceil(np.sqrt(MAX_MAPS)))
    angle = 0.3 * np.sin(np.arange(MAX_MAPS))
    rows = lambda scale, shrink: [
        [float(np.cos(a) * 1.05 / k * scale), float(-np.sin(a) * 1.05 / k),
         float(np.sin(a) * 1.05 / k), float(np.cos(a) * 1.05 / k * scale),
         float((i % k) / k * shrink), float((i // k) / k)] for i, a in enumerate(angle)]
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        for name, scale, shrink in (("a", 1.0, 1.0), ("b", 0.9, 0.95)):
            (folder / f"{name}.yaml").write_text(
                "maps:\n" + "".join(f"  - {row}\n" for row in rows(scale, shrink)))
        config = folder / "many.yaml"
        config.write_text("name: many\ninitial: a.yaml\nfinal: b.yaml\nframes: 4\n"
                          "locus: {resolution: 6}\npoints: {count: 4000}\n"
                          "render: {width: 64, height: 36}\n")
        started = time.perf_counter()
        process = subprocess.Popen([sys.executable, "-m", "pipeline", "movie", str(config),
                                    "--output", str(folder / "out")], cwd=REPO,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        memory = TreeMemory(process.pid)
        _, err = process.communicate()
        peak = memory.stop()
        seconds = time.perf_counter() - started
        ok = process.returncode == 0 and peak < 1.5 * 2**30
        print(f"- {MAX_MAPS} maps, 6 x 6 locus, 4 frames: {seconds:.1f} s, exit "
              f"{process.returncode}, peak {peak / 2**20:.0f} MiB  [{'ok' if ok else 'OVER'}]")


def bench_hd_frames() -> None:
    """One frame per style at the final preset (1920 x 1080, antialiased, its points and
    motion blur), and what the default movie would cost."""
    print("\n## One frame per style at quality final (1920 x 1080, antialias 0.3, the final "
          "points, motion blur 8), and the default movie at 1080p")
    cores = os.cpu_count() or 1
    for name in ("cloud.yaml", "sierpinski-tree.yaml", "dragon-sierpinski.yaml"):
        with tempfile.TemporaryDirectory() as folder:
            config = load_config(name, quality="final")
            pipeline = Pipeline(config, Path(folder) / "out", quiet=True)
            frame = config.frames // 2
            pipeline.update("render", [frame], progress=False)
            cpu, wall, _ = povray_figures(pipeline.ws.logs_dir)
            movie = config.frames * cpu / cores
            print(f"- {config.style:<7} ({name}, {config.points.count} points): {cpu:.1f} CPU-s, "
                  f"{wall:.1f} s of wall; {config.frames} frames on this machine ({cores} cores)"
                  f" about {movie / 60:.1f} min, per node of a cluster with N cores: "
                  f"{config.frames * cpu:.0f} / N core-seconds")


def bench_blur() -> None:
    """Motion blur's cost: points, scenes and render of 24 frames from nothing, S = 8 against
    no blur (the stages before points are shared and not counted)."""
    import yaml
    print("\n## Motion blur, 8 sub-frames against none: points + scenes + render of 24 frames "
          "(goal: <= 1.3 x)")
    for name in ("cloud.yaml", "dragon-sierpinski.yaml"):
        seconds = {}
        for samples in (1, 8):
            doc = yaml.safe_load((REPO / "configs" / name).read_text())
            doc.update(frames=24, motion_blur={"samples": samples})
            with tempfile.TemporaryDirectory() as folder:
                config_file = REPO / "configs" / f".bench-blur-{samples}.yaml"
                try:
                    config_file.write_text(yaml.safe_dump(doc))
                    config = load_config(config_file)
                    pipeline = Pipeline(config, Path(folder) / "out", quiet=True)
                    pipeline.update("path")
                    started = time.time()
                    pipeline.update("render", progress=False)
                    seconds[samples] = time.time() - started
                finally:
                    config_file.unlink(missing_ok=True)
        ratio = seconds[8] / seconds[1]
        print(f"- {name}: {seconds[1]:.1f} s without blur, {seconds[8]:.1f} s with 8 sub-frames: "
              f"{ratio:.2f} x  [{'ok' if ratio <= 1.3 else 'MISSED'} vs 1.3 x]")


def main() -> int:
    print(f"# Benchmark on {machine()}")
    bench_locus()
    bench_movie()
    bench_movie("sierpinski-tree.yaml", default=False)
    bench_scaling()
    bench_many_maps()
    from tests.bench_locus import bench_adaptive_locus
    bench_adaptive_locus()
    from tests.bench_chaos import bench_chaos_game
    bench_chaos_game()
    from tests.bench_preview import bench_preview
    bench_preview()
    bench_hd_frames()
    bench_blur()
    from tests.bench_pacing import bench_pacing
    bench_pacing()
    return 0


if __name__ == "__main__":
    sys.exit(main())
