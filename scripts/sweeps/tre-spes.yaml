# TRE frame rate against the number of SPEs, on one Cell and on the 2-way SMP (docs/sweeps.md).
# cell.spes is per chip (1-8), so two chips give 2-16 SPEs in steps of 2; one SPE always
# compresses, the others ray-trace, so 1 SPE in all (1 chip, cell.spes = 1) is not a TRE
# configuration: that point fails by design (rtlm exits 2) and is kept as a failed row.
# Affordable: tre-default's 320x180 frames on its 1024x1024 map, 4 frames, no G5 baseline run.
name: tre-spes
scenes: tre-default
fidelity: at
frames: 4
set:
  tre.g5.enable: false
grid:
  cell.chips: [1, 2]
  cell.spes: {range: [1, 8]}
