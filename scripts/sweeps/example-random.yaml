# A seeded random sample over the example platform (docs/sweeps.md): memory latency and
# generator count against the frame rate. Cheap (well under a second a point).
name: example-random
scenes: example
fidelity: at
frames: 1
random:
  samples: 40
  seed: 1
  params:
    example.generators: {int: [1, 16]}
    example.memory.latency: {choice: [5 ns, 20 ns, 80 ns]}
    example.generator.think_cycles: {logint: [1, 1000]}
