# The robustness study's randomisation of training copies (results/robustness.md): about the middle
# of the suite's sizes, so the largest test perturbations (4 deg, 4 cm, 50 % light, 30 % colours,
# 6 distractors) stay unseen. Sourced by robustness_study.sh and real_robot_model.sh: `mgu rerender`
# arguments, one list for both.
RERENDER=(--copies 3 --keep-source --camera-deg 3 --camera-cm 2 --light 0.3 --colours 0.15 --distractors 2
          --copy-seed 0 --workers 2)
