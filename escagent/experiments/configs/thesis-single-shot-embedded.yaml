# The thesis' single-shot grid on the embedded Gemma 3 270M (no server needed):
# 6 levels x NLWM x base/CoT x matrix/text x 3 repeats = 144 episodes.
name: thesis-single-shot-embedded
description: "Thesis single-shot grid on the embedded Gemma 3 270M: 6 levels x NLWM x base/CoT x matrix/text x 3 repeats"
levels: [lvl_1, lvl_3, lvl_5, lvl_9, lvl_11, lvl_12]
repeats: 3
agents:
  - name: single-shot
axes:
  models:
    - {label: gemma3-270m, backend: llamacpp}
  world_models: [none, gold]
  prompts: [base, cot]
  encodings: [matrix, text]
