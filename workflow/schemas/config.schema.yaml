$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  Configuration of the cpd workflow: experiment metadata only (threads and
  cluster resources live in profiles). Every section has defaults; unknown keys
  are rejected everywhere.
type: object
additionalProperties: false
properties:
  results_dir:
    description: >-
      Where this config's results go (relative to the working directory). Each
      scale has its own, so one scale never replaces another's results.
    type: string
    pattern: "^[A-Za-z0-9_.-]+(/[A-Za-z0-9_.-]+)*$"
    default: results
  logs_dir:
    description: Where this config's job logs and benchmarks go.
    type: string
    pattern: "^[A-Za-z0-9_.-]+(/[A-Za-z0-9_.-]+)*$"
    default: logs
  objects:
    description: The stream of experiences, in order; one expert per object.
    type: array
    minItems: 1
    uniqueItems: true
    items:
      $ref: "#/$defs/object"
    default: [cube, rect, bunny, cross, teddy]
  expert_seeds:
    description: PPO seeds trained per object; the best by evaluation return is selected.
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 0}
    default: [0]
  expert_method:
    description: >-
      How each expert is trained. ppo: stable-baselines3 PPO from scratch (MlpPolicy).
      gait_residual: a periodic open-loop gait found by CMA-ES (section gait), then
      PPO trains a residual on top of it (cpd.experts.residual); needs the gait's
      period in physics.gait_clock.
    type: string
    enum: [ppo, gait_residual]
    default: ppo
  expert_overrides:
    description: >-
      Per-object expert recipes. For an object named here (one of `objects`), its
      experts train with these keys merged over the config's, as a --configfile
      overlay merges: expert_method, and any keys of the gait, ppo and physics
      sections. Each object's merged recipe is checked like a whole config.
      physics.gait_clock cannot differ, since every expert and the student read the
      same observation; demonstrations, students and the tables keep the config's
      physics, and the experts table names each object's recipe.
    type: object
    default: {}
    propertyNames: {pattern: "^[a-z][a-z0-9]*$"}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        expert_method: {type: string, enum: [ppo, gait_residual]}
        gait: {type: object}
        ppo: {type: object}
        physics: {type: object, not: {required: [gait_clock]}}
  gait:
    description: >-
      The gait primitive of expert_method gait_residual: a Fourier series of `period`
      env steps with `harmonics` harmonics per finger torque, found by CMA-ES on the
      mean score over `starts` perturbed starts per candidate; every `check_every`
      generations the distribution's mean is checked on `check_episodes` starts of
      their own, and the best check is the gait.
    type: object
    additionalProperties: false
    default: {}
    properties:
      period: {description: Gait period in env steps (0.01 s each)., type: integer, minimum: 2, default: 20}
      harmonics: {type: integer, minimum: 1, default: 1}
      popsize: {description: CMA-ES candidates per generation., type: integer, minimum: 2, default: 10}
      generations: {type: integer, minimum: 1, default: 10}
      starts: {description: Perturbed starts per candidate (common to a generation)., type: integer, minimum: 1, default: 4}
      sigma: {description: CMA-ES initial step size., type: number, exclusiveMinimum: 0, default: 0.8}
      objective:
        description: >-
          What the search maximises and its checks compare: upright_score (yaw
          earned while the object's tilt stays within 30 degrees of its start, so a
          tumble earns nothing) or score (the paper's task score).
        type: string
        enum: [upright_score, score]
        default: upright_score
      check_every: {description: Generations between checks (the last is always checked)., type: integer, minimum: 1, default: 5}
      check_episodes: {type: integer, minimum: 1, default: 10}
      residual_scale:
        description: >-
          What the residual may change: the executed mean is gait + residual_scale *
          (the residual network's output), its std residual_scale * exp(log_std).
        type: number
        exclusiveMinimum: 0
        default: 0.5
  physics:
    description: Simulation settings shared by training, demonstrations and evaluation.
    type: object
    additionalProperties: false
    default: {}
    properties:
      bullet_time_step:
        description: PyBullet substep in seconds; one action lasts 0.01 s.
        type: number
        exclusiveMinimum: 0
        maximum: 0.001
        default: 0.0004
      reset_mode:
        description: >-
          settle: every reset rebuilds the scene and settles it for 0.5 s, the
          authors' episode exactly. snapshot: settle once, restore that state into
          a rebuilt world at each reset (half an episode of physics cheaper;
          history-free too, but rollouts leave the authors' after a few steps).
        type: string
        enum: [settle, snapshot]
        default: settle
      init_noise:
        description: Scale of the initial object yaw/position perturbation (0 = deterministic).
        type: number
        minimum: 0
        default: 0.0
      reward:
        description: "Reward variant: paper (the paper's per-step formula) or somogym (the authors' code)."
        type: string
        enum: [paper, somogym]
        default: paper
      solver_iterations:
        description: "PyBullet solver iterations; null keeps PyBullet's default (50). With bullet_time_step 0.001, 20 iterations is the fast preset (benchmarks/env_speed.py)."
        type: [integer, "null"]
        minimum: 1
        default: null
      gait_clock:
        description: >-
          Periods (env steps) whose phase (sin, cos of 2 pi t / period) is appended to
          every observation: experts', demonstrations' and students' alike. Empty: none.
        type: array
        uniqueItems: true
        items: {type: integer, minimum: 2}
        default: []
  ppo:
    description: Expert training with stable-baselines3 PPO (MlpPolicy defaults otherwise).
    type: object
    additionalProperties: false
    default: {}
    properties:
      total_timesteps:
        description: Environment steps per expert, a multiple of n_steps * n_envs.
        type: integer
        minimum: 1
        default: 100000
      n_envs: {description: Parallel environments per job (run in one process)., type: integer, minimum: 1, default: 1}
      n_steps: {description: Rollout length per environment., type: integer, minimum: 1, default: 2000}
      batch_size: {description: PPO minibatch size in transitions., type: integer, minimum: 2, default: 100}
      n_epochs: {type: integer, minimum: 1, default: 10}
      learning_rate: {type: number, exclusiveMinimum: 0, default: 0.001}
      gamma: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.99}
      gae_lambda: {type: number, minimum: 0, maximum: 1, default: 0.95}
      clip_range: {type: number, exclusiveMinimum: 0, default: 0.2}
      ent_coef: {description: Entropy bonus., type: number, minimum: 0, default: 0.0}
      vf_coef: {type: number, minimum: 0, default: 0.5}
      max_grad_norm: {type: number, exclusiveMinimum: 0, default: 0.5}
      log_std_init: {description: Initial log-std of the Gaussian policy., type: number, default: 0.0}
      reward_scale:
        description: "Multiplier of the training reward only (returns of ~1e3 make the value loss swamp the clipped policy gradient); evaluations, demonstrations and tables use the unscaled reward."
        type: number
        exclusiveMinimum: 0
        default: 1.0
      eval_every:
        description: Evaluate every this many steps, a multiple of n_steps * n_envs.
        type: integer
        minimum: 1
        default: 10000
      eval_episodes: {description: Deterministic episodes per evaluation., type: integer, minimum: 1, default: 1}
  demos:
    description: Demonstrations sampled from each selected expert (stochastic actions).
    type: object
    additionalProperties: false
    default: {}
    properties:
      episodes: {type: integer, minimum: 1, default: 100}
      seed: {type: integer, minimum: 0, default: 0}
  record:
    description: Rerun recordings of one rollout per policy and object.
    type: object
    additionalProperties: false
    default: {}
    properties:
      seed: {type: integer, minimum: 0, default: 0}
  distill:
    description: Supervised training of the student on each experience.
    type: object
    additionalProperties: false
    default: {}
    properties:
      epochs: {description: Epochs per experience., type: integer, minimum: 1, default: 10}
      batch_size:
        description: >-
          Minibatch size in transitions; even, since replay minibatches are half
          current experience, half memory.
        type: integer
        minimum: 2
        multipleOf: 2
        default: 100
      optimizer: {type: string, enum: [adadelta, adam, sgd], default: adadelta}
      lr: {type: number, exclusiveMinimum: 0, default: 1.0}
      loss:
        description: Loss used by the continual strategies (the loss table uses `losses`).
        $ref: "#/$defs/loss"
        default: kl
      priority:
        description: Episode key that ReplayRP and ReplayRPR prioritise.
        type: string
        enum: [return, score]
        default: return
  strategies:
    description: >-
      Continual strategies compared in the cpd tables: names of cpd.distill.strategies'
      registry (Naive, Cumulative, ReplayBR, ReplayEX, ReplayRP, ReplayRPR, ReplayHerding, LwF,
      OnlineEWC) or of a strategy_modules file; checked against it after the schema (Joint is the loss table's).
    type: array
    minItems: 1
    uniqueItems: true
    items:
      type: string
    default: [Naive, ReplayBR, ReplayRP, ReplayRPR, ReplayEX, Cumulative]
  strategy_modules:
    description: >-
      Python files, relative to the working directory, that register strategies of their
      own (cpd.distill.strategies.register_strategy; docs/extending.md).
    type: array
    uniqueItems: true
    items: {type: string}
    default: []
  memory_sizes:
    description: >-
      Replay memory sizes M, in episodes of the paper's 1000-episode demonstration: a memory
      keeps the share M / 1000 of a demonstration (at least one episode of 100 transitions).
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, exclusiveMinimum: 0}
    default: [100]
  losses:
    description: Distillation losses compared with Joint training (the loss table).
    type: array
    minItems: 1
    uniqueItems: true
    items:
      $ref: "#/$defs/loss"
    default: [mse, nll, kl]
  unseen_objects:
    description: >-
      Objects never in the stream (all-zero one-hot) on which every expert and
      final student is scored (results/tables/unseen.csv).
    type: array
    uniqueItems: true
    items: {type: string, enum: [cylinder, plank]}
    default: [cylinder, plank]
  runs:
    description: Independent distillation runs (seeds 0 .. runs-1) per setting.
    type: integer
    minimum: 1
    default: 1
  selection:
    description: >-
      Choosing each object's expert. Every expert job keeps its top_k checkpoints by
      training evaluation; selection re-scores each of every seed on episodes of its own
      (never the experts' evaluation episodes nor the demonstrations' starts) and picks
      the highest mean in-hand score, min(score, upright score).
    type: object
    additionalProperties: false
    default: {}
    properties:
      top_k: {description: Checkpoints kept per expert seed., type: integer, minimum: 1, default: 3}
      episodes: {description: Deterministic selection episodes per checkpoint., type: integer, minimum: 10, default: 10}
  eval:
    description: Evaluation of students and experts on every object of the stream.
    type: object
    additionalProperties: false
    default: {}
    properties:
      episodes: {description: Deterministic episodes per object., type: integer, minimum: 1, default: 1}
      seed: {type: integer, minimum: 0, default: 0}
$defs:
  object:
    type: string
    enum: [bunny, cross, cube, rect, teddy]
  loss:
    type: string
    enum: [mse, nll, kl, kl_exact]
