"""The mathematical core: arrays and dataclasses in, arrays and dataclasses out.

``ifs`` (the model, the chaos game), ``polar`` (polar decomposition), ``morph`` (the family
T(u, v)), ``connectivity`` (Hata's criterion, certified), ``locus`` (verdicts over a grid of
(u, v)), ``path`` (a connected route through it), ``chaos`` (the chaos game's loop, compiled
by numba), ``slab`` and ``numerals`` (the cloud's volume and the scenes' numbers as compiled
loops), ``native`` (those loops and the splat's, built ahead of time) and ``parallel``
(interleaved work on the cores).  Nothing here imports a file format, an image or plotting
library, a subprocess or a cluster library, or any other floor of the package (a test checks
it).
"""
