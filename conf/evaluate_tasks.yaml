# python -m trainers.evaluate_tasks checkpoint=<run_dir or policy.pt> episodes=20 [tasks=[tower3,insert2]]
checkpoint: null
tasks: null             # null: every task of the policy's world (conf/task/*.yaml over its PDDL domain)
episodes: 20
seed: 5000              # the benchmarks' final evaluation (bench/RESULTS.md); never a training env's start or
                        # the in-training evaluation's (train.yaml: eval.seed=1000)

hydra:
  run:
    dir: outputs/evaluate_tasks/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
