# The fling-to-fold's flip: the sleeve arm laid further over the body (FlingToFoldParams.sleeve_flip_extra_m) in
# full t-shirt episodes with the heuristic, against the shipped 0 (experiments/paper.yaml's heuristic-f2f cell, the
# same seeds). Only the episodes with a fling-to-fold differ (7 of seeds 0-14 at commit 23a97e8).
#   python -m executive bench experiments/f2f_flip.yaml --workers 2
name: f2f_flip
doc: The fling-to-fold's sleeve arm laid further over at the flip, full t-shirt episodes, heuristic policy.
backend: sim
episodes: 15
seed: 0
horizon: 10
quick: {episodes: 2, garments: [tshirt]}
cells:
  - name: f2f-flip-0.08
    method: Heuristic (image only)
    approach: Fling-to-fold (sleeve +8 cm at the flip)
    tree: trees/fling_to_fold.yaml
    garment: tshirt
    policy: heuristic
    skill_params: {fling_to_fold: {sleeve_flip_extra_m: 0.08}}
  - name: f2f-flip-0.15
    method: Heuristic (image only)
    approach: Fling-to-fold (sleeve +15 cm at the flip)
    tree: trees/fling_to_fold.yaml
    garment: tshirt
    policy: heuristic
    skill_params: {fling_to_fold: {sleeve_flip_extra_m: 0.15}}
