# Two commands for a fresh machine; each first installs whatever is missing (scripts/setup.sh).
PY := .venv/bin/python

.PHONY: setup demo test bench
setup:
	bash scripts/setup.sh

demo: setup    ## the main job: scripted operators chained by the PDDL planner
	$(PY) -m envs.demo task=stack episodes=20 seed=0

test: setup    ## the whole test suite on the real simulator
	$(PY) -m pytest

bench: setup   ## speed and success figures recorded in bench/RESULTS.md
	$(PY) bench/speed/env_throughput.py
	$(PY) bench/speed/planner_throughput.py
	$(PY) bench/learning/scripted_operators.py
	$(PY) bench/speed/update_throughput.py
