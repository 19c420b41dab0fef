# Mobile-PBR frame rate and frames per joule against the RTTC FIFO depth (the chip: 48, one per
# PE), on three workloads (docs/sweeps.md):
#   synthetic      mpbr-synthetic as built in (4800 uniform 100-500-cycle tasks per frame)
#   write-bound    short tasks that only write, 2 banks, 2-cycle writes: the FIFO fills
#                  (bench_mpbr's FIFO sweep, verification/bench/bench_mpbr.cpp)
#   rt torus knot  mpbr-default's ray tracing with the object at 0.2 of the view (not 0.4):
#                  ~52k ray tasks instead of ~300k, about 4 s a point
name: mpbr-fifo
grid:
  mpbr.rttc.fifo_depth: [1, 2, 4, 8, 16, 32, 48, 64]
list:
  - {label: synthetic, scene: mpbr-synthetic}
  - {label: write-bound, scene: mpbr-synthetic, mpbr.workload.min_cycles: 50,
     mpbr.workload.max_cycles: 250, mpbr.workload.mem_per_kcycle: 40,
     mpbr.workload.write_fraction: 1, mpbr.array.banks: 2, mpbr.sched.write_latency: 2}
  - {label: rt torus knot, scene: mpbr-default, mpbr.object.view_share: 0.2}
