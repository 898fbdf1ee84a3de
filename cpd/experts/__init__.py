"""Stage 1, experts: one PPO policy per object and seed, and the best seed per object.

Reads the config's ``ppo`` and ``physics``; writes per seed ``best_model.zip``,
``final_model.zip``, ``evaluations.csv`` and ``meta.json`` (``train``, resumable from
``checkpoints``), per object ``selected.json`` and ``selected_model.zip`` (``select``),
and the selected expert's per-episode ``scores.csv`` (``scores``).
"""
