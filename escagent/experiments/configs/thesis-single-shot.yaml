# The thesis' single-shot grid (W. Xia, Tufts 2025, chapter 5): 6 levels x NLWM (without/with the
# gold world model) x prompt (base/CoT) x encoding (matrix/text) x its 3 Ollama models x 3 repeats
# = 432 episodes, one model call each. Needs an Ollama server with the three models pulled
# (`ollama pull llama3:70b qwen2.5:14b deepseek-r1:8b`); the embedded-model version of the same
# grid is thesis-single-shot-embedded. Model labels match the thesis' tables (byModel).
name: thesis-single-shot
description: "Thesis single-shot grid: 6 levels x NLWM x base/CoT x matrix/text x 3 Ollama models x 3 repeats"
levels: [lvl_1, lvl_3, lvl_5, lvl_9, lvl_11, lvl_12]
repeats: 3
agents:
  - name: single-shot
axes:
  models:
    - {label: llama3, backend: ollama, model: "llama3:70b"}
    - {label: qwen, backend: ollama, model: "qwen2.5:14b"}
    - {label: deepseek, backend: ollama, model: "deepseek-r1:8b"}
  world_models: [none, gold]
  prompts: [base, cot]
  encodings: [matrix, text]
