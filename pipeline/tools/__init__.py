"""The external programs: POV-Ray (``povray``), ffmpeg (``ffmpeg``), Dask (``dask``) and
SLURM (``slurm``).  Each module owns one program; nothing else starts it."""
