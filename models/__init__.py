"""BiMaMa-Net (network, inference policy, training), baselines, datasets and annotators.

Main entry points (import from their modules; this package keeps imports light):
- models.config.get_config("paper" | "cpu") -> NetConfig; models.network.BiMaMaNet(cfg)
- models.policy.Policy / BiMaMaPolicy(net, precision="fp32"|"bf16", compile=False) -> propose(obs, reach) -> Proposal
- models.baselines.MaxValueMapPolicy, OnlyFlingsPolicy; models.heuristic.HeuristicSmoothingPolicy
- models.action.Action, PixelPose, Primitive
- models.dataset.DatasetWriter / ActionDataset; models.authors.AuthorsDataset
- models.checkpoint.load_checkpoint / save_checkpoint; models.train.train
- models.annotator.Annotator / GroundTruthOracle
CLI: ``python -m models train ...`` and ``python -m models info ckpt.pt``.
"""
