# Mobile-PBR frame rate and frames per joule against the PE array's size (the chip: 8 x 6),
# ray-tracing mpbr-default's torus knot at 0.2 of the view (~52k ray tasks, about 4 s a point;
# docs/sweeps.md). The FIFO follows the PE count (mpbr.rttc.fifo_depth = 0).
name: mpbr-array
scenes: mpbr-default
set:
  mpbr.object.view_share: 0.2
grid:
  mpbr.array.rows: [2, 4, 8, 12]
  mpbr.array.cols: [3, 6, 12]
