"""Evaluation of runs, from the true state (the experimenter's view): the walking report
(:mod:`.walking`), the push-recovery report (:mod:`.push_recovery`) and the geometric
metrics they use (:mod:`.geometry`: robot-obstacle collisions and clearance, ground
polygons)."""
