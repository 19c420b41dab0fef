# Mobile-PBR frame rate and frames per joule against the PE datapath width (the chip: 64 bits
# for intersection; 8-64 supported), ray-tracing mpbr-default's torus knot at 0.2 of the view
# and the four spheres (mirror, glass: secondary rays) at 0.2 (docs/sweeps.md).
name: mpbr-width
grid:
  mpbr.pe.width: [16, 24, 32, 40, 48, 56, 64]
list:
  - {label: torus knot, scene: mpbr-default, mpbr.object.view_share: 0.2}
  - {label: spheres, scene: mpbr-spheres, mpbr.object.view_share: 0.2}
