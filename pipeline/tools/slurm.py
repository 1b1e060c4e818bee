"""SLURM batch jobs: prepare (locus .. scenes), an array of frame shards, then the movie.

The scripts run the checkout's command line (they ``cd`` into it and put it on ``PYTHONPATH``),
so their nodes share the checkout.  Dask's workers need nothing of it: see ``tools.dask``.
"""

from __future__ import annotations

import shlex
from pathlib import Path

__all__ = ["slurm_scripts"]


def slurm_scripts(*, config_path: Path, output: Path, root: Path, repo: Path, python: str,
                  frames: int, cluster_settings: dict) -> dict[str, str]:
    """sbatch scripts: prepare (locus .. scenes), an array of frame shards, then the movie.

    ``cluster_settings['jobs']`` array tasks each render ``--shard $SLURM_ARRAY_TASK_ID/N``.
    """
    tasks = max(1, min(cluster_settings["jobs"], frames))
    q = shlex.quote
    common = [f"#SBATCH --time={cluster_settings['walltime']}",
              # SLURM writes sizes as 4G or 500M.
              f"#SBATCH --mem={cluster_settings['memory'].replace('GB', 'G').replace('MB', 'M')}"]
    if cluster_settings["queue"]:
        common.append(f"#SBATCH --partition={cluster_settings['queue']}")
    if cluster_settings["account"]:
        common.append(f"#SBATCH --account={cluster_settings['account']}")
    logs = root / "slurm"
    base = f"cd {q(str(repo))}\nexport PYTHONPATH={q(str(repo))}${{PYTHONPATH:+:$PYTHONPATH}}\n"
    pipe = f"{q(python)} -m pipeline"
    where = f"{q(str(config_path))} --output {q(str(output))}"

    def script(name: str, extra: list[str], body: str) -> str:
        header = ["#!/bin/bash", f"#SBATCH --job-name={root.name}-{name}",
                  f"#SBATCH --output={logs}/{name}-%A_%a.out" if name == "frames"
                  else f"#SBATCH --output={logs}/{name}-%j.out", *common, *extra]
        return "\n".join(header) + "\nset -euo pipefail\n" + base + body + "\n"

    scripts = {
        "prepare.sbatch": script("prepare", ["#SBATCH --cpus-per-task=2"],
                                 f"{pipe} scenes {where}"),
        "frames.sbatch": script(
            "frames", [f"#SBATCH --array=0-{tasks - 1}",
                       f"#SBATCH --cpus-per-task={cluster_settings['cores']}"],
            f"{pipe} render {where} --quiet --workers {cluster_settings['cores']} "
            f"--shard \"$SLURM_ARRAY_TASK_ID/{tasks}\""),
        "movie.sbatch": script("movie", ["#SBATCH --cpus-per-task=1"], f"{pipe} movie {where}"),
    }
    scripts["submit.sh"] = (
        "#!/bin/bash\n# Submits the three jobs, each waiting for the one before to succeed.\n"
        "set -euo pipefail\n"
        f"cd {q(str(logs))}\n"
        "prepare=$(sbatch --parsable prepare.sbatch)\n"
        "frames=$(sbatch --parsable --dependency=afterok:$prepare frames.sbatch)\n"
        "movie=$(sbatch --parsable --dependency=afterok:$frames movie.sbatch)\n"
        'echo "submitted: prepare $prepare, frames $frames (array), movie $movie"\n')
    return scripts
