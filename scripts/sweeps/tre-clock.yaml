# TRE frame rate against the Cell clock (the paper runs 2.4 and 3.2 GHz), one and two chips,
# all eight SPEs per chip (docs/sweeps.md). Same affordable settings as tre-spes.yaml.
name: tre-clock
scenes: tre-default
fidelity: at
frames: 4
set:
  tre.g5.enable: false
grid:
  cell.chips: [1, 2]
  cell.clock: [1600000000, 2400000000, 3200000000, 4000000000]
