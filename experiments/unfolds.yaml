# The towel's pick-and-places (thirteenth session), seeds 30-59 as experiments/towel_default.yaml:
#   python -m executive bench experiments/unfolds.yaml --workers 2
# In the shipped runs a pick-and-place of a towel at coverage 0.80-0.92 gained +0.014 coverage at the median (276
# pick-and-places over the eleventh and twelfth sessions' towel runs, 24 % of them lost coverage), and 14 of 30
# towels ran out of the horizon. The template unfold's picks are now tried raised flap first
# (models.heuristic_template.UNFOLD_KINDS); the mirrored far end first was the default before. The cells name their
# corner_fling_below (0.8 stays the default). Run at commit 33334fc (seeds 30-59) and 4788d84 (--seed 0), before the
# smoothing grasps took one layer only (4600b0c).
name: unfolds
doc: The towel's template unfolds, raised flap first vs mirrored end first; a corner fling before a pull up to 0.92.
backend: sim
episodes: 30
seed: 30
horizon: 10
quick: {episodes: 2, garments: [towel]}
defaults:
  instruction: {towel: ""}
cells:
  - name: heuristic-towel-raised
    method: Heuristic (image only), unfolds pick the raised flap first (the default)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    policy_params: {corner_fling_below: 0.8}
  - name: heuristic-towel-raised-cornerfling092
    method: Heuristic (image only), raised-flap unfolds, a corner fling before a pull up to coverage 0.92
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    policy_params: {corner_fling_below: 0.92}
  - name: heuristic-towel-mirror
    method: Heuristic (image only), unfolds pick the mirrored far end first (the default until the thirteenth session)
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    policy_params: {unfold_kinds: [mirror, edge], corner_fling_below: 0.8}
  # with the one-layer smoothing grasps (911f618 on): corner flings of a half-spread towel (0.6-0.8) often threw it
  # back (0.74 -> 0.49 in four of the shipped run's towels); pulls there instead
  - name: heuristic-towel-cornerfling060
    method: Heuristic (image only), shipped, corner flings only below coverage 0.6
    approach: Instruction
    tree: trees/instruction_fold.yaml
    garment: towel
    policy: heuristic
    policy_params: {corner_fling_below: 0.6}
