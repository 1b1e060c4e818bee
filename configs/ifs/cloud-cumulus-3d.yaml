name: cloud-cumulus-3d
description: "A 3-D cumulus heap, y up, on a flat base at y = 0 (the base maps fix it; the flanks and the top stand on them): three squat base puffs 120 degrees apart about the vertical, three flanks tilted 28 degrees outwards between them, and a rounded top."
source: "designed for this project: a 3-D cloud as a union of overlapping contracted puffs, each a shrunk copy of the whole turned about the vertical (the flanks also tilted outwards), after the 2-D cloud-cumulus.yaml and Karam et al.'s cloud IFS"
maps:
  - linear: [[0.58, 0, 0], [0, 0.4, 0], [0, 0, 0.58]]   # base puff towards azimuth 90, turned 0
    translation: [0, 0, 0.24]
  - linear: [[-0.29, 0, 0.502294734], [0, 0.4, 0], [-0.502294734, 0, -0.29]]   # base puff towards azimuth 210, turned 120
    translation: [-0.207846097, 0, -0.12]
  - linear: [[-0.29, 0, -0.502294734], [0, 0.4, 0], [0.502294734, 0, -0.29]]   # base puff towards azimuth 330, turned 240
    translation: [0.207846097, 0, -0.12]
  - linear: [[0.333107064, 0.20328715, 0.312592416], [-0.231169617, 0.441473796, -0.0407614407], [-0.292575275, -0.117367891, 0.388103706]]   # flank towards azimuth 30, tilted 28 out
    translation: [0.138564065, 0.2, 0.08]
  - linear: [[-0.419931153, -0.20328715, 0.179811461], [-0.231169617, 0.441473796, -0.0407614407], [-0.142191542, -0.117367891, -0.464764826]]   # flank towards azimuth 150, tilted 28 out
    translation: [-0.138564065, 0.2, 0.08]
  - linear: [[0.0868240888, 0, -0.492403877], [-0.231169617, 0.441473796, -0.0407614407], [0.434766817, 0.234735781, 0.0766611202]]   # flank towards azimuth 270, tilted 28 out
    translation: [0, 0.2, -0.16]
  - linear: [[0.142350475, 0, 0.531259204], [0, 0.55, 0], [-0.531259204, 0, 0.142350475]]   # top, turned 75
    translation: [0, 0.3, 0]
weights: [0.1424, 0.1424, 0.1424, 0.1323, 0.1323, 0.1323, 0.1759]
