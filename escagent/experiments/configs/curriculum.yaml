# The curriculum run: the discovery agent plays lvl_1 -> lvl_3 -> lvl_5 -> lvl_9 -> lvl_11 -> lvl_12
# in that order, carrying one memory through the chain (one memory database per seed, under the
# sweep's folder). Each seed is one chain; an interrupted step restarts from the memory it began
# with (the sweep snapshots memory_db before every step).
name: curriculum
description: "Curriculum: discovery agent, lvl_1 -> 3 -> 5 -> 9 -> 11 -> 12 with one carried memory, 5 seeds"
levels: [lvl_1, lvl_3, lvl_5, lvl_9, lvl_11, lvl_12]
curriculum: true
seeds: {start: 0, count: 5}
agents:
  - name: discovery
    options:
      memory_db: "{run_dir}/memory/{chain}.sqlite"
      memory: curriculum
axes:
  models:
    - {label: gemma3-270m, backend: llamacpp}
