"""A single-node SLURM cluster (Debian's slurm-wlm and munge) in a temporary folder.

Used by the tests that submit the generated prepare / frames-array / movie jobs, and
dask-jobqueue's worker jobs, for real.  It needs root and the packages (`.ci/run` installs
them); elsewhere those tests are skipped.  Everything lives in its folder: the configuration
(which reaches the SLURM commands through the SLURM_CONF environment variable), its own munged
with its own key and socket, and ports of its own, so nothing under /etc or /run is touched and
two test runs on one machine do not meet.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

NEEDED = ("slurmctld", "slurmd", "sbatch", "squeue", "munged")


class SlurmDidNotStart(RuntimeError):
    """The daemons could not be started here: a property of the machine, not of the code."""


def slurm_missing() -> str | None:
    """Why a local SLURM cannot be started here, or None."""
    missing = [tool for tool in NEEDED if shutil.which(tool) is None]
    if missing:
        return f"not installed: {', '.join(missing)} (apt-get install -y slurm-wlm munge)"
    if os.geteuid() != 0:
        return "starting slurmctld, slurmd and munged needs root"
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("", 0))
        return s.getsockname()[1]


def _config(folder: Path) -> str:
    host = socket.gethostname().split(".")[0]
    cpus = os.cpu_count() or 1
    return f"""ClusterName=pipeline-test
SlurmctldHost={host}
SlurmctldPort={_free_port()}
SlurmdPort={_free_port()}
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket={folder}/munge/socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
ReturnToService=2
StateSaveLocation={folder}/state
SlurmdSpoolDir={folder}/spool
SlurmctldPidFile={folder}/slurmctld.pid
SlurmdPidFile={folder}/slurmd.pid
SlurmctldLogFile={folder}/slurmctld.log
SlurmdLogFile={folder}/slurmd.log
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName={host} CPUs={cpus} RealMemory=8000 State=UNKNOWN
PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP
"""


def _start_munged(folder: Path) -> None:
    """A munged of this cluster's own (as root, hence --force), with a fresh key."""
    folder.mkdir(mode=0o755, parents=True, exist_ok=True)
    key = folder / "key"
    key.write_bytes(os.urandom(1024))
    key.chmod(0o400)
    try:
        subprocess.run(["munged", "--force", f"--socket={folder}/socket", f"--key-file={key}",
                        f"--pid-file={folder}/pid", f"--log-file={folder}/log",
                        f"--seed-file={folder}/seed"], check=True, capture_output=True)
    except subprocess.CalledProcessError as exc:
        raise SlurmDidNotStart(f"munged failed: {exc.stderr.decode().strip()[-300:]}; "
                               f"see {folder}/log") from None


def _stop(pid_file: Path) -> None:
    with contextlib.suppress(OSError, ValueError):
        os.kill(int(pid_file.read_text()), signal.SIGTERM)


@contextlib.contextmanager
def local_slurm(folder: Path):
    """Start munged, slurmctld and slurmd; yield the environment to use."""
    for sub in ("state", "spool"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    conf = folder / "slurm.conf"
    conf.write_text(_config(folder))
    env = {**os.environ, "SLURM_CONF": str(conf)}
    _start_munged(folder / "munge")
    try:
        subprocess.run(["slurmctld", "-f", str(conf)], env=env, check=True)
        subprocess.run(["slurmd", "-f", str(conf)], env=env, check=True)
    except subprocess.CalledProcessError as exc:
        for pid_file in ("slurmd.pid", "slurmctld.pid", "munge/pid"):
            _stop(folder / pid_file)
        raise SlurmDidNotStart(f"{exc}; see {folder}/slurmctld.log") from None
    try:
        deadline = time.time() + 60
        while time.time() < deadline:
            state = subprocess.run(["sinfo", "-h", "-o", "%T"], env=env, capture_output=True,
                                   text=True).stdout.strip()
            if state in ("idle", "mixed", "allocated"):
                break
            time.sleep(0.5)
        else:
            raise SlurmDidNotStart(f"the node never became idle; see {folder}/slurmd.log")
        yield env
    finally:
        subprocess.run(["scancel", "--user=root"], env=env, capture_output=True)
        for pid_file in ("slurmd.pid", "slurmctld.pid", "munge/pid"):
            _stop(folder / pid_file)
