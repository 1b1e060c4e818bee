"""The stages of a film, one module each, and the table that declares them (``graph``).

``locus`` (where the shape stays connected), ``path`` (the route through it), ``points``
(per-frame point data), ``scenes`` (per-frame POV-Ray scenes), then POV-Ray renders each frame
(``pipeline.tools.povray``), and ``movie`` (the movie and the contact sheet).  Each function
takes the running stage (``pipeline.engine.runner.StageRun``: the config, the workspace, the
morph family) and writes its outputs; ``pipeline.engine`` decides when it runs.
"""
