# Single-shot vs the closed feedback loop vs self-discovery, on the same levels and seeds (so every
# pair is also compared with McNemar's test on the same level + seed), on the embedded model.
# None of the three is given the gold world model: single-shot plans from the picture alone, the
# feedback loop additionally sees what its actions did, discovery also verifies and keeps rules.
# Yardsticks at equal budget: the same three agents with a random-choice planner (the "random"
# backend: uniformly random schema-valid replies), the LLM-free explorer and uniform random actions.
name: agents-compare
description: "single-shot vs feedback vs discovery on the thesis' 6 levels, 10 seeds each, embedded model and a random-choice planner, beside the explorer and random agents"
levels: [lvl_1, lvl_3, lvl_5, lvl_9, lvl_11, lvl_12]
seeds: {start: 0, count: 10}
agents:
  - name: single-shot
    options: {nlwm: none, prompt: cot, encoding: text}
  - name: feedback
    options: {nlwm: none}
  - name: discovery
    options: {memory_db: "{run_dir}/memory/{key}.sqlite"}  # a fresh memory per episode
  - name: explorer
    options: {memory_db: "{run_dir}/memory/{key}.sqlite", max_steps: 300}
  - name: random
    options: {max_steps: 300}
axes:
  models:
    - {label: gemma3-270m, backend: llamacpp}
    - {label: random-planner, backend: random}
