"""POV-Ray scenes: per-frame declarations plus the frame's data, over hand-written styles.

The styles live in the checkout's ``scenes/`` folder (``cloud.inc``, ``tree.inc``,
``points.inc`` and what they share).  A generated ``frame_NNNN.pov`` holds only ``#declare``s
of numbers and one ``#include`` of the style (``pov``); its data file is a union of spheres for
``tree`` and ``points`` (``spheres``) or a df3 density for ``cloud`` (``density``).  The
camera is framed once for the whole movie (``framing``).  Only numbers and names the pipeline
makes itself are written into SDL, never text from a config: a scene could otherwise
``#fopen`` any file.
"""
