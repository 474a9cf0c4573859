# The `feedback-gemma-choices` row of benchmarks/agents.py as a resumable sweep (issue 11): the
# feedback loop on the untrained embedded Gemma 3 270M under the `choices` menu, at the budgets of
# the README's grounded-choices table (300 environment steps, 6 planner calls of up to 4 choices,
# 96 output tokens, no retries, one thread; 30 min per call before a timeout, as the loaded
# machine can take minutes per call), seeds 0-9 on the thesis' six curriculum levels.
# Run order is seed, then level, so a sweep stopped early has whole seeds on every level.
name: gemma-choices-thesis
description: "feedback loop, embedded Gemma 3 270M (untrained), choices menu, 6 levels x seeds 0-9"
levels: [lvl_1, lvl_3, lvl_5, lvl_9, lvl_11, lvl_12]
seeds: {start: 0, count: 10}
agents:
  - name: feedback
    options:
      env_steps: 300
      llm_calls: 6
      chunk: 4
      max_tokens: 96
      retries: 0
      backend: llamacpp
      backend_options: {n_threads: 1}
      actions: choices
      timeout_s: 1800
