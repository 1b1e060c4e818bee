name: tree-3d
description: "A 3-D tree, y up, standing on y = 0 with its top at y = 1: three boughs 120 degrees apart about the vertical, each a copy of the tree tilted 50 degrees out; a leader (the tree turned 60 degrees and shrunk); and a trunk map, a thin squeezed copy of the whole tree."
source: "designed for this project: a 3-D analogue of the library tree (tree.yaml), its two boughs become three by rotations about the vertical axis"
maps:
  - linear: [[0.270822132, 0.421324444, 0.227246751], [-0.322753249, 0.353533185, -0.270822132], [-0.353533185, 0, 0.421324444]]   # bough towards azimuth 0, 50 deg from the vertical
    translation: [0, 0.36, 0]
  - linear: [[0.438382496, -0.210662222, 0.256792164], [-0.0731622219, 0.353533185, 0.414923579], [-0.323987772, -0.364877671, 0.25376408]]   # bough towards azimuth 120, 50 deg from the vertical
    translation: [0, 0.36, 0]
  - linear: [[0.329015236, -0.210662222, 0.387130989], [0.395915471, 0.353533185, -0.144101447], [-0.193648947, 0.364877671, 0.36313134]]   # bough towards azimuth 240, 50 deg from the vertical
    translation: [0, 0.36, 0]
  - linear: [[0.275, 0, 0.476313972], [0, 0.55, 0], [-0.476313972, 0, 0.275]]   # leader, turned 60 deg about the vertical
    translation: [0, 0.45, 0]
  - linear: [[0.04, 0, 0], [0, 0.48, 0], [0, 0, 0.04]]   # trunk: the whole tree squeezed thin
    translation: [0, 0, 0]
weights: [0.2, 0.2, 0.2, 0.28, 0.12]
