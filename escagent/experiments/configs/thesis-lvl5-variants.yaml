# The thesis' goal-shift experiment (section 6.5): llama3:70b with the gold NLWM, the CoT prompt and
# the text encoding, 80 episodes on lvl_5 and on each variant whose goal moved (lvl_5b..lvl_5e)
# = 400 episodes. Needs Ollama with llama3:70b; for the embedded model run
#   escagent sweep thesis-lvl5-variants --set 'axes.models=[{label: gemma3-270m, backend: llamacpp}]'
name: thesis-lvl5-variants
description: "Thesis lvl_5 goal-shift experiment: llama3:70b, gold NLWM, CoT, text, 80 episodes per variant"
levels: [lvl_5, lvl_5b, lvl_5c, lvl_5d, lvl_5e]
seeds: {start: 0, count: 80}
agents:
  - name: single-shot
    options: {nlwm: gold, prompt: cot, encoding: text}
axes:
  models:
    - {label: llama3, backend: ollama, model: "llama3:70b"}
