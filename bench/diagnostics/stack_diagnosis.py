"""Why a placing head (stack, or insert with ``operator=insert``) does not place: its segments in
training-like episodes, phase by phase.

    python bench/diagnostics/stack_diagnosis.py checkpoint=runs/<run> episodes=20 seed=7000      # the learned heads, stochastic
    python bench/diagnostics/stack_diagnosis.py checkpoint=runs/<run> episodes=20 deterministic=true
    python bench/diagnostics/stack_diagnosis.py checkpoint=runs/<run> policy=scripted            # the scripted operators
    python bench/diagnostics/stack_diagnosis.py checkpoint=runs/<run> policy=scripted rewards=paper   # scored by another table
    python bench/diagnostics/stack_diagnosis.py checkpoint=runs/<insert run> operator=insert        # the insert head
    python bench/diagnostics/stack_diagnosis.py checkpoint=runs/<mix run> operator=insert task=insert   # a mix's head on one task

Runs the run's own training env (task, episode length, scheduler, rewards; ``task=<name>`` another task of
its world at that task's own length) for ``episodes``
episodes with the learned heads acting as in training (or the scripted operators), and reads every
step the operator runs. Per segment: where the bound cube starts and how close it gets to its rest
point (on the base cube, or seated in the slot: xy error; height above the rest point while within
``ON_TOP_XY`` of a base, ``ABOVE_XY`` of a slot), whether it is ever *placed* (touching the base and
off the tray; in a slot's throat, its centre less than half a cube above the tray), ever released
there, its largest tilt, where it ends, for how many of its last steps the arm held still (``end_still``: xyz
command under ``STILL``), and whether the operator succeeded (stacked or seated).
Per phase of a step (carry, over the goal held, placed held, released on the goal, dropped
elsewhere): steps, mean reward of the operator, the gripper command (its mean, its spread over the
steps, the head's own pre-tanh scale on it, and by how much its critic values opening there: Q with
the gripper command at +1 minus Q of the action taken), and how fast and how straight the xy command
heads for the goal (its norm; its cosine with the goal's direction), which shows where the reward's
optimum lies along the way and whether the head follows it. With a checkpoint, the critic's Q at
each segment's first step against the discounted return the segment actually collected (a lower
bound: it ignores what follows the segment); an exported policy (``bench/policies/*.pt``) has no critic, and its Q
columns read nan. Last line: ``stacked=<segments stacked>/<segments>``
(``inserted=`` for insert).
"""
from __future__ import annotations

from collections import defaultdict

import torch
from omegaconf import OmegaConf
from torchrl.envs.utils import ExplorationType, set_exploration_type

from bench.common import options
from bench.diagnostics.operator_failures import z_axis_tilt
from envs import constants as C
from envs.grounding import CubeBinding, rest_point
from envs.scripted import ScriptedOperators
from envs.tray import CUBE_HALF
from rlops.modules import operator_policy
from trainers.learner import Learner
from trainers.train import heads_of
from trainers.trained import Trained

PHASES = ("carry", "over_goal_held", "placed_held", "released_on_goal", "dropped_elsewhere")
STILL = 0.05             # an xyz command this small holds the arm still (end_still: the segment's last such steps)


def over_xy(tgt: int, num_cubes: int) -> float:
    """How far (m, xy) from its rest point a cube counts as over its target: a base's top face, or a slot's centre."""
    return C.ABOVE_XY if tgt >= num_cubes else C.ON_TOP_XY


def phase_of(s, blk: int, tgt: int) -> tuple[str, float, float, bool, float]:
    """The step's phase for the bound cube ``blk`` and its target ``tgt`` (a cube, or a slot past the
    cubes), its xy error and height above the rest point (m), whether it is placed, and its z-axis tilt (deg)."""
    cube = s["cube_pos"][0, blk]
    goal = rest_point(s, torch.tensor([tgt]))[0]
    xy, dz = float((cube - goal)[:2].norm()), float(cube[2] - goal[2])
    tilt = z_axis_tilt(s["cube_quat"][0, blk])
    held = bool(s["contact_cube_finger"][0, blk].any())
    if tgt >= s["cube_pos"].shape[1]:
        placed = xy < C.ABOVE_XY and float(cube[2]) < CUBE_HALF
    else:
        placed = bool(s["contact_cube_cube"][0, blk, tgt]) and not bool(s["contact_cube_tray"][0, blk])
    if placed:
        return ("placed_held" if held else "released_on_goal"), xy, dz, placed, tilt
    if not held:
        return "dropped_elsewhere", xy, dz, placed, tilt
    over = xy < over_xy(tgt, s["cube_pos"].shape[1])
    return ("over_goal_held" if over else "carry"), xy, dz, placed, tilt


def main():
    args = options(__doc__, {"checkpoint": "???", "episodes": 20, "seed": 7000, "deterministic": False,
                             "policy": "learned", "rewards": None, "operator": "stack", "task": None})
    trained = Trained.open(args.checkpoint)
    cfg = trained.config
    if args.rewards:
        cfg.env.rewards = args.rewards
    episodes, seed = args.episodes, args.seed
    scripted = args.policy == "scripted"
    env, task = trained.env(args.task or cfg.task, cfg.scheduler, seed=seed)       # the run's own training env
    if args.operator not in task.operators:
        raise SystemExit(f"operator={args.operator} is not one of {args.task or cfg.task.name}'s operators: "
                         f"{', '.join(task.operators)}")
    op = task.operators.index(args.operator)
    binding = CubeBinding(task, env.base_env.num_cubes)
    learner = Learner(OmegaConf.merge(cfg.learner, {"device": "cpu"}), trained.algorithm,     # for its critic
                      env.observation_spec["operator_obs"].shape[-1], env.action_spec.shape[-1], *heads_of(cfg, task))
    has_critic = "loss" in trained.state["models"]               # an exported policy has its actor only
    if has_critic:
        learner.load_state_dict(trained.state)
    actor = learner.actor if has_critic else trained.actor
    policy = ScriptedOperators(task, env.base_env.num_cubes) if scripted else operator_policy(actor)
    gamma = float(cfg.learner.gamma)
    exploration = ExplorationType.DETERMINISTIC if args.deterministic else ExplorationType.RANDOM
    phase_steps, phase_reward, phase_grip = defaultdict(int), defaultdict(float), defaultdict(float)
    phase_speed, phase_cos = defaultdict(float), defaultdict(float)
    phase_grip_sq, phase_scale, phase_open_gain = defaultdict(float), defaultdict(float), defaultdict(float)
    if args.operator not in learner.trained_heads:
        raise SystemExit(f"operator={args.operator} has no trained head in this run (learner.heads): "
                         f"{', '.join(learner.trained_heads)}")
    K, column = learner.loss.critic.num_operators, learner.trained_heads.index(args.operator)   # the critic's heads
    segments, current = [], None
    env.set_seed(seed)
    with torch.no_grad(), set_exploration_type(exploration):
        for _ in range(episodes):
            td = env.reset()
            for _ in range(env.base_env.episode_steps):
                td = policy(td)
                running = int(td["operator"][0]) == op
                if running:
                    opened = td["action"].clone()
                    opened[:, 3] = 1.0                     # the taken action and the same with the gripper open, in one pass
                    actions = torch.cat([td["action"], opened]).unsqueeze(1).expand(-1, K, -1)
                    critic = learner.loss.critic
                    q_taken, q_open = (critic(td["operator_obs"].expand(2, -1), actions).min(0).values[:, column]
                                       if has_critic else torch.full((2,), float("nan")))
                    grip_scale = float(actor(td["operator_obs"])[1][0, op, 3])
                blk, tgt = (int(v[0]) for v in binding(td["binding"]))
                to_goal_xy = (td["state", "cube_pos"][0, blk] - rest_point(td["state"], torch.tensor([tgt]))[0])[:2]
                if running and current is None:
                    current = {"q0": float(q_taken), "ret": 0.0, "steps": 0, "min_xy": 1.0,
                               "min_dz_over": None, "placed": False, "released_over": False, "done": False,
                               "max_tilt": 0.0, "still": 0}
                td = env.step(td)
                if running:
                    nxt = td["next"]
                    phase, xy, dz, placed, tilt = phase_of(nxt["state"], blk, tgt)
                    r = float(nxt["reward"][0, op])
                    if current["steps"] == 0:
                        current["start_xy"], current["start_dz"] = xy, dz
                    current["ret"] += gamma ** current["steps"] * r
                    current["steps"] += 1
                    current["min_xy"] = min(current["min_xy"], xy)
                    current["end_xy"], current["end_dz"], current["max_tilt"] = xy, dz, max(current["max_tilt"], tilt)
                    if xy < over_xy(tgt, env.base_env.num_cubes):
                        current["min_dz_over"] = dz if current["min_dz_over"] is None else min(current["min_dz_over"], dz)
                    current["placed"] |= placed
                    current["still"] = current["still"] + 1 if float(td["action"][0, :3].norm()) < STILL else 0
                    current["released_over"] |= phase == "released_on_goal"
                    current["done"] |= bool(nxt["operator_success"][0, op])
                    phase_steps[phase] += 1
                    phase_reward[phase] += r
                    phase_grip[phase] += float(td["action"][0, 3])
                    phase_grip_sq[phase] += float(td["action"][0, 3]) ** 2
                    phase_scale[phase] += grip_scale
                    phase_open_gain[phase] += float(q_open - q_taken)
                    a_xy, to_goal = td["action"][0, :2], -to_goal_xy
                    phase_speed[phase] += float(a_xy.norm())
                    phase_cos[phase] += float(torch.nn.functional.cosine_similarity(a_xy, to_goal, dim=0))
                done = bool(td["next", "done"][0])
                ends = done or int(td["next", "operator"][0]) != op or int(td["next", "sched_steps"][0]) == 0
                if current is not None and (not running or ends):
                    segments.append(current)
                    current = None
                if done:
                    break
                td = env.step_mdp(td)
    env.close()
    print(f"policy={'scripted' if scripted else 'learned'} exploration={exploration.name} episodes={episodes} "
          f"seed={seed} frames={trained.frames} rewards={cfg.env.rewards}")
    print(f"phase               steps  mean_{args.operator}_reward  mean_grip_action  grip_spread  grip_scale  "
          "q_open_minus_taken  mean_|a_xy|  mean_cos(a_xy,to_goal)")
    for p in PHASES:
        n = phase_steps[p]
        if n:
            mean = phase_grip[p] / n
            spread = max(phase_grip_sq[p] / n - mean ** 2, 0.0) ** 0.5
            print(f"{p:18s} {n:6d}  {phase_reward[p] / n:17.2f}  {mean:+16.2f}  {spread:11.3f}  "
                  f"{phase_scale[p] / n:10.3f}  {phase_open_gain[p] / n:+18.2f}  "
                  f"{phase_speed[p] / n:11.2f}  {phase_cos[p] / n:+22.2f}")
    done = {"stack": "stacked", "insert": "inserted"}.get(args.operator, "succeeded")
    for i, s in enumerate(segments):
        over = "-" if s["min_dz_over"] is None else f"{1000 * s['min_dz_over']:6.1f}"
        print(f"segment {i:3d} steps={s['steps']:3d} start_xy={1000 * s['start_xy']:6.1f}mm "
              f"start_dz={1000 * s['start_dz']:6.1f}mm min_xy={1000 * s['min_xy']:6.1f}mm "
              f"min_dz_over_goal={over}mm end_xy={1000 * s['end_xy']:6.1f}mm end_dz={1000 * s['end_dz']:6.1f}mm "
              f"max_tilt={s['max_tilt']:4.1f}deg placed={int(s['placed'])} released_over={int(s['released_over'])} "
              f"end_still={s['still']:3d} {done}={int(s['done'])} q0={s['q0']:6.2f} return={s['ret']:6.2f}")
    n = max(len(segments), 1)
    near = sum(s["min_xy"] < C.ON_TOP_XY for s in segments)
    print(f"segments={len(segments)} mean_steps={sum(s['steps'] for s in segments) / n:.1f} "
          f"reached_xy_2cm={near} placed={sum(s['placed'] for s in segments)} "
          f"mean_q0={sum(s['q0'] for s in segments) / n:.2f} mean_return={sum(s['ret'] for s in segments) / n:.2f}")
    print(f"{done}={sum(s['done'] for s in segments)}/{len(segments)}")


if __name__ == "__main__":
    main()
