"""Per-operator rewards (paper Table III, elements 1-10) and success tests, relative to the binding.

``CubeRewards(task, num_cubes)`` is the scoring callable for ``rlops.transforms.OperatorRewards``: given
the step's input tensordict (``action``, ``binding``) and its ``next`` tensordict (``state``) it
returns every operator's reward and instantaneous success, ``[B, K]`` each, in ``operators``
order. The binding names ``(gripper, block, thing)`` (``envs.grounding.CubeBinding``).
Numbered helpers are the table's elements; shaping details follow the authors' code; e11, e12, the
``rlops`` tables are rlops' (see ``RLOPS``). Stack's and insert's success are the task's own tests
(``envs.tray.on_top``, ``seated``) for the bound cube and target.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from envs import constants as C
from envs.grounding import CubeBinding, graspable, rest_point
from envs.tray import CUBE_HALF, WORKSPACE_HIGH, WORKSPACE_LOW

SPARSE = 1.5            # value of a sparse element inside its threshold (authors' code)
NEAR_BLOCK = 0.02       # e3: EE-block distance of the sparse term
MOVE_NEAR = 0.04        # e8: block velocity only counts with the EE this close to the block
LIMIT_MARGIN = 0.005    # workspace penalty: within 5 mm of a face
BASE_REST_TOL = 0.005   # base block knocked off its rest height by more than this
PLACED = 5.0            # e11: the cube rests where it goes, released (above any held state's total)
DROP_HEIGHT = 0.01      # e1_graded_let_go: a cube this little above its base, centred, lands on it if let go
TOWARD = 5.0 / 0.05     # e12, per metre the cube came closer to its goal in the step: e8's 5 per m/s at 20 Hz
WITHDRAWN = 0.03        # e13: the TCP this far above its placed cube's centre has the fingertips 1 cm over its top
CENTRED = 0.01          # e14: a cube this far off its base's or slot's centre (xy) earns a quarter of it
REACH_HOVER = 0.05      # e15: reach keeps the TCP this far above its cube's centre while far from it,
REACH_FREE = 0.04       # e15: and comes down freely within this xy distance (the floor ramps up over the next 4 cm)


# Table III: each operator's reward is the sum of its elements (plus the shared penalties).
TABLE_III = {
    "open": ("e1_open", "e2", "e3"),
    "close": ("e1_close", "e2", "e3"),
    "reach": ("e4",),
    "lift": ("e1_close", "e4", "e5", "e6"),
    "move": ("e3", "e4", "e5", "e7", "e8", "e9"),
    "stack": ("e1_release", "e2", "e3", "e4", "e5", "e7", "e8", "e10", "knocked_extra"),
    "insert": ("e3", "e4", "e10"),
}
# rlops' rewards (``env.rewards=rlops``, the default) change Table III twice; ``env.rewards=paper``
# is the table as published. Measurements behind both: docs/architecture.md, "Rewards".
# - reach also scores an opening gripper action (e1_open): nothing else held its gripper action;
#   learned reach heads closed the gripper in 8 of 10 failed Algorithm 2 trials, and closed Panda
#   fingers stop the TCP about 4 cm from the cube's centre.
# - stack and insert score e11, the cube resting where it goes and released: on scripted STACK
#   episodes the stack reward was 7.6 per step holding the cube closed within 1 cm of its goal and
#   5.8 once placed and released (4.2 with the arm withdrawn), so hovering was its optimum; insert
#   likewise scores about 3.5 holding the cube at the slot and 1.0 seated and released.
RLOPS = {**TABLE_III, "reach": ("e1_open", "e4"),
         "stack": (*TABLE_III["stack"], "e11"), "insert": (*TABLE_III["insert"], "e11")}


def _let_go(table: dict) -> dict:
    """Stack's gripper term scores only the letting go of a placed cube (e1_let_go), not the holding
    of one elsewhere. Under e1_release a held cube that touches down on its base loses the +1 closing
    earned: on scripted STACK episodes the stack reward was 7.22 per step held over the goal, 6.20
    placed and still held, 10.70 released on the base (bench/diagnostics/stack_diagnosis.py), so a head lowering
    the cube while it holds it meets a step down just before the +5 of e11."""
    return {**table, "stack": tuple("e1_let_go" if e == "e1_release" else e for e in table["stack"])}


def _toward(table: dict) -> dict:
    """Stack scores the cube's speed toward its goal (e12) instead of its speed in any direction
    (e8), at e8's scale; insert scores it too. A learned stack head (40 k frames) carried its cube
    at full speed (|a_xy| 1.14) but in no particular direction (cosine 0.13 with the goal's, the
    scripted stack's 0.94): e8 paid up to 1.0 per step for speed alone, while e10, 1 - tanh(10 d),
    is flat where stack's runs start, 10-24 cm from the goal (bench/RESULTS.md)."""
    return {**table, "stack": tuple("e12" if e == "e8" else e for e in table["stack"]),
            "insert": (*table["insert"], "e12")}


def _graded_let_go(table: dict) -> dict:
    """As ``_let_go``, but the letting go scores in proportion to the gripper command, (a_g + 1) / 2,
    wherever letting go stacks the cube: placed, or centred (``ABOVE_XY``) less than ``DROP_HEIGHT``
    above its rest point (e1_graded_let_go). Learned stack heads at 50 k frames (let_go + toward)
    carried the cube over the goal in 12 of 12 segments and held it 1-4 mm above its rest point,
    closed (-0.97), exploring the command a few hundredths around its mean: a score that steps at
    a_g = 0, and only on contact, never reached their critic (bench/RESULTS.md)."""
    return {**table, "stack": tuple("e1_graded_let_go" if e == "e1_release" else e for e in table["stack"])}


def _insert_let_go(table: dict) -> dict:
    """Insert also scores letting go in proportion to the gripper command where letting go seats the
    cube: centred over its slot (``SLOT_XY``) less than ``DROP_HEIGHT`` above its seated rest, which is
    inside the throat (e1_graded_let_go). Insert's own elements have no gripper term, and on scripted
    INSERT episodes its reward was 3.41 per step held over the slot, 2.10 held in the throat and 5.55
    released there (``bench/diagnostics/stack_diagnosis.py operator=insert policy=scripted``): the step
    down just before the +5 of e11 that ``_graded_let_go`` removed for stack."""
    return {**table, "insert": (*table["insert"], "e1_graded_let_go")}


def _withdraw(table: dict, operators: tuple = ("stack", "insert")) -> dict:
    """Once its cube rests where it goes, released, the placing ``operators`` score the arm rising clear of it
    (e13, up to ``WITHDRAWN`` above the cube's centre) instead of the TCP's nearness to it (e3, e4,
    which then stop counting). Under e3 and e4 the placed optimum keeps the open fingers around the
    cube, and the next operator's reach, which does not see that cube, sweeps it off its base: on
    TOWER3 the reach after a learned stack undid the placement 29 times in 8 episodes, none after the
    scripted stack, which rises after letting go (bench/RESULTS.md, "One set of operators"). Measured on
    the task mix, the fingers rise but TOWER3 did not move: the reach clips an off-centre tower. On the
    teacher-free mix, whose stack already centres (``rlops_graded_let_go_toward_centre_withdraw``), zero-shot
    TOWER3 rose from 0.20 to 0.85 and INSERT fell from 0.98 to 0.90 (seed 0, 120 k)."""
    swap = {"e3": "e3_until_placed", "e4": "e4_until_placed"}
    return {**table, **{o: (*(swap.get(e, e) for e in table[o]), "e13") for o in operators}}


def _centre(table: dict, operators: tuple = ("stack",)) -> dict:
    """Stack also scores its cube centred over its base (e14, 2 x ``SPARSE`` at the centre, a quarter
    at ``CENTRED``), carried or placed. The learned stack set its cube 13-16 mm off its base's centre
    (on_top accepts 20 mm), the scripted one 2 mm, and the next reach clipped the overhang, scripted
    or learned; e10 paid 0.87 against 0.98 and e11 the same +5 for either (bench/RESULTS.md, "One set
    of operators"). Measured on the task mix with ``_withdraw``: the cube lands 4 mm off centre, TOWER3 0.75.
    ``operators=("insert",)``: insert scores its cube centred over its slot the same way. The learned insert
    heads of the withdraw mix set the cube down beside the slot's mouth, 7-16 mm off its centre, and held still,
    or left it in the lead-in 3-7 mm above its seat until the time-out (e10's slope there is a hundredth per mm;
    the throat's clearance is 0.5 mm), where the scripted insert centres to 0.1-0.5 mm first. Measured on the task
    mix with ``_withdraw``: INSERT 1.00, zero-shot INSERT2 0.90, INSERT_STACK and STACK_ON_SEATED 0.80 (seed 0,
    120 k; bench/RESULTS.md, "Insert paid for centring its cube")."""
    return {**table, **{o: (*table[o], "e14") for o in operators}}


def _reach_from_above(table: dict) -> dict:
    """Reach loses up to ``SPARSE`` per step (e15), in proportion to the shortfall, for its TCP below a floor
    ``REACH_HOVER`` over its cube's centre while more than ``2 * REACH_FREE`` away in x-y, the floor ramping
    down to nothing at ``REACH_FREE``: it crosses high and comes down near its cube, as the scripted reach
    does (rise, cross, descend). A reach reads its own cube only, so whatever the last operator left under
    the fingers is swept off on a low path: on INSERT2 the learned reach pulled the seated cube0 out of its
    slot 8 times in 10 episodes (``cubes_rl_withdraw.pt``, chained 0.60), the scripted reach in its place
    never (0.70, its failures the learned insert's), and the learned insert hands over with the TCP 0.7 cm
    below the seated cube's top (bench/RESULTS.md). Two tighter floors left reach without one success in
    30 k frames: the full cost for any downward command or a low TCP beyond 1 cm, and a cone as high as the
    TCP is far (the head hovered 5 cm over its cube)."""
    return {**table, "reach": (*table["reach"], "e15")}


def _reach_grasp(table: dict) -> dict:
    """Reach also scores ``SPARSE`` per step while the planner's effect of it holds, its cube graspable (the TCP
    within ``GRASP_DISTANCE``, 1 cm, the fingers apart) (e16). e4 pays 0.80 at 2 cm and 0.90 at 1 cm and Table III's
    success test accepts 2 cm, but the planner moves on to close only once graspable holds: learned chains that fail
    loop on 45-step reaches that come within 2 cm and never make their cube graspable (bench/RESULTS.md, "The reach
    loop"). On the task mix with ``_withdraw`` STACK chained 1.00 and the loop was gone, but INSERT fell from 0.90 to
    0.74, the learned insert now the failing operator (seed 0, 120 k)."""
    return {**table, "reach": (*table["reach"], "e16")}


STACK_RL = _centre(_toward(_graded_let_go(RLOPS)))   # stack_rl_v5's and v6's table (and cubes_rl's); stack_rl adds e16
# Each change measured alone and together (bench/RESULTS.md, "STACK from rewards alone").
REWARDS = {"rlops": RLOPS, "paper": TABLE_III, "rlops_let_go": _let_go(RLOPS), "rlops_toward": _toward(RLOPS),
           "rlops_let_go_toward": _toward(_let_go(RLOPS)), "rlops_graded_let_go_toward": _toward(_graded_let_go(RLOPS)),
           "rlops_graded_let_go_toward_insert": _insert_let_go(_toward(_graded_let_go(RLOPS))),
           "rlops_withdraw": _withdraw(RLOPS), "rlops_withdraw_centre": _centre(_withdraw(RLOPS)),
           "rlops_graded_let_go_toward_centre": STACK_RL, "rlops_graded_let_go_toward_centre_withdraw": _withdraw(STACK_RL),
           "rlops_graded_let_go_toward_centre_stack_withdraw": _withdraw(STACK_RL, ("stack",)),
           "rlops_graded_let_go_toward_centre_withdraw_insert": _insert_let_go(_withdraw(STACK_RL)),
           "rlops_graded_let_go_toward_centre_withdraw_reach_above": _reach_from_above(_withdraw(STACK_RL)),
           "rlops_graded_let_go_toward_centre_reach_grasp": _reach_grasp(STACK_RL),
           "rlops_graded_let_go_toward_centre_withdraw_reach_grasp": _reach_grasp(_withdraw(STACK_RL)),
           "rlops_graded_let_go_toward_centre_withdraw_slot_centre": _centre(_withdraw(STACK_RL), ("insert",)),
           "rlops_graded_let_go_toward_centre_withdraw_slot_centre_reach_grasp":
               _reach_grasp(_centre(_withdraw(STACK_RL), ("insert",)))}
ELEMENTS = ("e1_open", "e1_close", "e1_release", "e1_let_go", "e1_graded_let_go", "e2", "e3", "e3_until_placed",
            "e4", "e4_until_placed", "e5", "e6", "e7", "e8", "e9", "e10", "e11", "e12", "e13", "e14", "e15", "e16",
            "penalties", "knocked_extra", "undone")


def resting(s) -> torch.Tensor:
    """bool ``[B, N]``: each cube rests where a goal may want it, on another cube (touching, centred,
    a cube height up, off the tray) or seated in a slot; fingers on it or not."""
    d = s["cube_pos"][:, :, None] - s["cube_pos"][:, None]                       # [B, N, N]: cube i - cube j
    on = s["contact_cube_cube"] & (d[..., 2] > C.ON_TOP_DZ) & (d[..., :2].norm(dim=-1) < C.ON_TOP_XY)
    return (on.any(-1) & ~s["contact_cube_tray"]) | s["cube_seated"].any(-1)


class CubeRewards:
    """``undo_penalty``: what every operator loses for each cube other than its bound one that stops
    resting on a cube or in a slot in the step (``resting``), a frame condition the PDDL operators
    state (reach, lift, stack do not delete another block's onTop or inSlot) and Table III leaves out:
    reach's reward does not care that the open fingers around a cube it just stacked sweep it off the
    tower on the way to the next cube (bench/diagnostics/chain_failures.py on TOWER3). 0: Table III's."""
    OPERATORS = tuple(TABLE_III)

    def __init__(self, task, num_cubes: int, rewards: str = "rlops", undo_penalty: float = 0.0):
        if rewards not in REWARDS:
            raise ValueError(f"env.rewards={rewards!r} is unknown; choose one of {', '.join(REWARDS)}")
        table = REWARDS[rewards]
        unknown = [o for o in task.operators if o not in table]
        if unknown:
            raise ValueError(f"no cube-world reward for operator(s) {unknown}; "
                             f"rewards exist for {', '.join(table)}")
        self.operators = tuple(task.operators)
        self.binding = CubeBinding(task, num_cubes)
        self.lo, self.hi = torch.tensor(WORKSPACE_LOW), torch.tensor(WORKSPACE_HIGH)
        # mixing matrix [elements, operators]: reward = elements @ mix
        self.mix = torch.tensor([[float(e in table[o] or e == "penalties") for o in self.operators]
                                 for e in ELEMENTS])
        self.mix[ELEMENTS.index("undone")] = -float(undo_penalty)

    def __call__(self, td: TensorDictBase, next_td: TensorDictBase):
        s, a = next_td["state"], td["action"]
        bound, tgt = self.binding(td["binding"])
        B, N = s["cube_pos"].shape[:2]
        dev = a.device
        rows = torch.arange(B, device=dev)
        blk, has_tgt, base_idx = bound.clamp(min=0), tgt >= 0, tgt.clamp(min=0, max=N - 1)
        onto_cube = has_tgt & (tgt < N)
        per_cube = torch.cat([s["cube_pos"], s["cube_linvel"], s["cube_acc"]], -1)[rows, blk]
        cube, linvel, acc_vec = per_cube[:, :3], per_cube[:, 3:6], per_cube[:, 6:]
        h = cube[:, 2] - CUBE_HALF
        goal = rest_point(s, tgt)
        grip, a_xyz = a[:, 3], a[:, :3]
        before = td["state"]
        before_to_goal = before["cube_pos"][rows, blk] - rest_point(before, tgt)
        d_ee, speed, acc, d_goal, d_goal_before, a_norm, tcp_speed = torch.stack(
            [cube - s["tcp_pos"], linvel, acc_vec, cube - goal, before_to_goal, a_xyz, s["tcp_vel"]], 1
        ).norm(dim=-1).unbind(1)

        placed = (s["contact_cube_cube"][rows, blk, base_idx] & onto_cube
                  & (cube[:, 2] - goal[:, 2] + 2 * CUBE_HALF > C.ON_TOP_DZ) & ~s["contact_cube_tray"][rows, blk])
        released = ~s["contact_cube_finger"][rows, blk].any(-1)
        goal_xy, goal_dz = (cube - goal)[:, :2].norm(dim=-1), cube[:, 2] - goal[:, 2]
        tcp_xy = (cube - s["tcp_pos"])[:, :2].norm(dim=-1)
        stacked = placed & released & (goal_xy < C.ON_TOP_XY)                          # the task's on_top
        drop_zone = (placed | (onto_cube & (goal_xy < C.ABOVE_XY) & (goal_dz > 0) & (goal_dz < DROP_HEIGHT))
                     | ((tgt >= N) & (goal_xy < C.SLOT_XY) & (goal_dz < DROP_HEIGHT)))              # in a slot's throat
        slot_idx = (tgt - N).clamp(min=0, max=s["cube_seated"].shape[2] - 1)
        seated = s["cube_seated"][rows, blk, slot_idx] & (tgt >= N)                      # the task's seated
        at_lo = s["tcp_pos"] < self.lo.to(dev) + LIMIT_MARGIN
        at_hi = s["tcp_pos"] > self.hi.to(dev) - LIMIT_MARGIN
        limit = -0.1 * ((-a_xyz).clamp(min=0) * at_lo + a_xyz.clamp(min=0) * at_hi).sum(-1)
        base_z = s["cube_pos"][rows, base_idx, 2]
        knocked = (onto_cube & ((base_z - CUBE_HALF).abs() > BASE_REST_TOL)
                   & ~s["contact_cube_cube"][rows, base_idx].any(-1)).float()
        others = torch.arange(N, device=dev) != bound.unsqueeze(-1)                # [B, N]
        undone = (resting(before) & ~resting(s) & others).sum(-1).float()
        opens, closes = grip > 0, grip < 0
        fingers = s["finger_open"]
        done = stacked | seated
        at_block, nearness = SPARSE * (d_ee < NEAR_BLOCK).float(), 1 - torch.tanh(10 * d_ee)
        elements = torch.stack([
            opens.float(), closes.float(), (opens == placed).float(), (opens & placed).float(),   # e1 (5 uses)
            drop_zone * (grip + 1) / 2,
            -0.1 * a_norm,                                                              # e2
            at_block, at_block * ~done,                                                 # e3, until placed
            nearness, nearness * ~done,                                                 # e4, until placed
            ((fingers > C.GRIP_OK[0]) & (fingers < C.GRIP_OK[1])).all(-1).float(),      # e5
            (h / 0.08).clamp(max=SPARSE),                                               # e6
            SPARSE * (h > C.LIFTED_HEIGHT).float(),                                     # e7
            5 * speed * (d_ee < MOVE_NEAR).float(),                                     # e8
            -0.1 * acc.clamp(max=SPARSE),                                               # e9
            (1 - torch.tanh(10 * d_goal)) * has_tgt.float(),                            # e10
            PLACED * done.float(),                                                      # e11
            TOWARD * (d_goal_before - d_goal) * has_tgt.float(),                        # e12
            SPARSE * ((s["tcp_pos"][:, 2] - cube[:, 2]) / WITHDRAWN).clamp(0, 1) * done,  # e13
            2 * SPARSE * (1 - torch.tanh(goal_xy / CENTRED)) * has_tgt.float(),       # e14
            -SPARSE * (cube[:, 2] + REACH_HOVER * ((tcp_xy - REACH_FREE) / REACH_FREE).clamp(0, 1)   # e15
                       - s["tcp_pos"][:, 2]).clamp(min=0).div(REACH_HOVER).clamp(max=1),
            SPARSE * graspable(s)[rows, blk].float(),                                  # e16
            limit - 0.1 * knocked,                                                      # every operator
            -0.2 * knocked,                                                             # stack: -0.3 in all
            undone,                                                                     # x -undo_penalty, all
        ], -1)
        near = (d_ee < 0.1) & (tcp_speed < 0.08)
        success = {
            "open": opens & near,
            "close": closes & near,
            "reach": d_ee < C.REACH_DISTANCE,
            "lift": h > C.LIFT_HEIGHT,
            "move": (speed > C.MOVING_SPEED) & (acc < C.MOVING_MAX_ACCEL) & (h > C.LIFTED_HEIGHT),
            "stack": stacked,
            "insert": seated,
        }
        ok = torch.stack([success[o] for o in self.operators], -1) & (bound >= 0).unsqueeze(-1)
        return elements @ self.mix.to(dev), ok
