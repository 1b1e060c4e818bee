name: fern-3d
description: "A 3-D Barnsley fern, y up, standing on y = 0 and about 1 tall: each frond is the fern shrunk and turned 20 degrees about the vertical, so the leaflet pairs spiral round the stem, and the leaflets tilt 25 degrees out of the picture plane."
source: "designed for this project: a 3-D analogue of Barnsley's fern (Fractals Everywhere, 1988; barnsley-fern.yaml) at a tenth of its size, the mirrored leaflet replaced by a turned one"
maps:
  - linear: [[0.012, 0, 0], [0, 0.16, 0], [0, 0, 0.012]]   # stem: the whole fern squeezed thin
    translation: [0, 0, 0]
  - linear: [[0.797852028, 0.0376257465, 0.290717122], [-0.0400404831, 0.849056394, 0], [-0.290394389, -0.0136946518, 0.798738728]]   # frond: the fern shrunk by 0.85, bent 2.7 deg and turned 20 deg about the vertical
    translation: [0, 0.16, 0]
  - linear: [[0.174769025, -0.236052495, -0.126785479], [0.229813333, 0.218547787, 0], [0.0814961347, -0.110073086, 0.271892336]]   # left leaflet, turned 25 deg out of the picture plane
    translation: [0, 0.16, 0]
  - linear: [[0.174769025, 0.236052495, 0.126785479], [-0.229813333, 0.218547787, 0], [-0.0814961347, -0.110073086, 0.271892336]]   # right leaflet, turned 25 deg the other way
    translation: [0, 0.044, 0]
weights: [0.02, 0.84, 0.07, 0.07]
