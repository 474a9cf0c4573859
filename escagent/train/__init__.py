"""Training the embedded planner on verified experience (``escagent train``).

* :mod:`.experts`: the LLM-free experts (the explorer, the oracle) choosing options of the same
  ``choices`` menu the LLM sees;
* :mod:`.teacher`: runs an expert through the real closed loop (agent, reporter, history, menu)
  as a backend, recording each planner prompt with the reply that picks the expert's option;
* :mod:`.data`: ``escagent train data``: expert episodes on generated training levels, kept only
  when they reached the goal with what they relied on verified, written as JSONL with a manifest;
* :mod:`.base_model`: the packaged Gemma 3 270M read by ``transformers`` (cached dequantised);
* :mod:`.fit`: ``escagent train fit``: LoRA fine-tuning of it on that data, loss on the reply
  tokens only (the ``train`` extra: torch, transformers, peft, gguf; imported only there);
* :mod:`.decide`: one grammar-constrained menu choice of a base or tuned model (checks).
"""
