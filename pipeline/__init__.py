"""Fractal metamorphosis render pipeline: one IFS becomes another, filmed with POV-Ray.

The package is built in floors; each imports only the floors below it:

- ``maths``   the mathematical core (IFS and chaos game, polar decomposition, the morph family
              T(u, v), connectedness, the locus, the path): numpy, scipy and numba only;
- ``formats`` files in and out: configs, IFS files, PLY, images, the stages' artefacts;
- ``scene``   POV-Ray scene text and data (numbers only into SDL);
- ``tools``   the external programs: POV-Ray, ffmpeg, Dask, SLURM;
- ``stages``  the stage table (``stages.graph``) and one module per stage;
- ``engine``  freshness, locks, the runner, frame rendering and the Make include, all
              derived from the stage table;
- ``cli``     the command line (``python -m pipeline``, ``fractal-morph``).

This file imports nothing on purpose: ``python -m pipeline render-frame`` runs once per group of
frames under ``make -j`` and must start quickly.
"""
