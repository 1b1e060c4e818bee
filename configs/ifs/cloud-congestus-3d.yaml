name: cloud-congestus-3d
description: "A 3-D towering cumulus (congestus), y up, on a flat base at y = 0: three squat base puffs on a narrower footprint, three flanks tilted 20 degrees outwards, and a large crown lifted high, so the cloud stands some 1.6 times as tall as the heap."
source: "designed for this project: a 3-D cloud as a union of overlapping contracted puffs, each a shrunk copy of the whole turned about the vertical (the flanks also tilted outwards), after the 2-D cloud-cumulus.yaml and Karam et al.'s cloud IFS"
maps:
  - linear: [[0.5, 0, 0], [0, 0.32, 0], [0, 0, 0.5]]   # base puff towards azimuth 90, turned 0
    translation: [0, 0, 0.17]
  - linear: [[-0.25, 0, 0.433012702], [0, 0.32, 0], [-0.433012702, 0, -0.25]]   # base puff towards azimuth 210, turned 120
    translation: [-0.147224319, 0, -0.085]
  - linear: [[-0.25, 0, -0.433012702], [0, 0.32, 0], [0.433012702, 0, -0.25]]   # base puff towards azimuth 330, turned 240
    translation: [0.147224319, 0, -0.085]
  - linear: [[0.300136274, 0.124403216, 0.266161712], [-0.141466117, 0.394670901, -0.0249442933], [-0.257498649, -0.0718242301, 0.323937842]]   # flank towards azimuth 30, tilted 20 out
    translation: [0.0866025404, 0.28, 0.05]
  - linear: [[-0.373068509, -0.124403216, 0.147457545], [-0.141466117, 0.394670901, -0.0249442933], [-0.131176314, -0.0718242301, -0.392471725]]   # flank towards azimuth 150, tilted 20 out
    translation: [-0.0866025404, 0.28, 0.05]
  - linear: [[0.0729322346, 0, -0.413619256], [-0.141466117, 0.394670901, -0.0249442933], [0.388674963, 0.14364846, 0.0685338827]]   # flank towards azimuth 270, tilted 20 out
    translation: [0, 0.28, -0.1]
  - linear: [[0.155291427, 0, 0.579555496], [0, 0.6, 0], [-0.579555496, 0, 0.155291427]]   # crown, turned 75
    translation: [0, 0.42, 0]
weights: [0.1179, 0.1179, 0.1179, 0.1092, 0.1092, 0.1092, 0.3187]
