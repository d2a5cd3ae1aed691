"""train: stable-baselines3 training of learned search policies for ``acp_search_v0``.

=====================  ======================================================================
``train.wrappers``     mixed teams (some robots scripted), the DWAA allocation channel, and
                       ``SingleRobotEnv``, a single-agent Gymnasium env (``acp/SingleRobot-v0``)
``train.macro``        macro actions: ``MacroActionEnv`` (PettingZoo wrapper, a goal cell per
                       decision, routed by the grid follower) and its twin ``MacroPolicy``
``train.macro_sb3``    an SB3 model trained on ``MacroActionEnv`` as an ``acp_env`` policy
``train.vec_env``      the parameter-sharing SB3 ``VecEnv`` adapter, in-process and with worker
                       processes (slot k·m+i is robot i of env copy k)
``train.features``     ``BeliefCNN``, the default feature extractor (belief raster + state)
``train.config``       ``TrainConfig``: the validated YAML of ``acp train`` (``configs/train/``)
``train.trainer``      ``train(config, out_dir, resume)``: build, learn, evaluate, checkpoint
``train.evaluation``   evaluation during training on held-out seeds, beside ``pf_dwaa``
``train.callbacks``    SB3 callbacks: progress bar, episode metrics, periodic tasks, timing
``train.copies``       env copies and the worker process (no torch: workers stay light)
``train.policy``       ``SB3Policy``: a trained model as an ``acp_env`` policy (method ``sb3``)
``train.cli``          ``acp train TRAIN.yaml [--out DIR] [--resume]``
``train.bench``        ``train_agent_steps_per_s`` for ``acp bench``
=====================  ======================================================================

``acp/SingleRobot-v0`` is registered with Gymnasium by ``import acp_env`` (see
:mod:`acp_env.registration`); importing ``train`` imports nothing else (no torch), so env worker
processes stay light.
"""

from __future__ import annotations

from acp_env.registration import SINGLE_ROBOT_ID

__all__ = ["SINGLE_ROBOT_ID"]
