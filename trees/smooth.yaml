tree: smooth
doc: >
  Smooth the garment until the policy answers Sufficiently Smoothed or the horizon is used up. Each loop iteration
  observes, asks the policy, and either stops (smoothed) or acts once. Acting has bounded grasp retries, next-best
  candidates on IK/collision failures, and a move-to-centre fallback; a garment lying too far is first moved closer.
  Every look starts with GoHome: a primitive that failed mid-way (cloth still held, arms up) is recovered first.
params:
  horizon: {default: 10, doc: "H: smoothing actions allowed (the paper uses 10)"}
  grasp_retries: {default: 2, doc: "tries of the same action after a grasp failure"}
  candidates: {default: 20, doc: "next-best candidates tried after IK/collision failures (reference: 20)"}
  exit_after: {default: "none", doc: "primitives that end smoothing once executed (fling_to_fold for F2F)"}
  offer: {default: "none", doc: "primitives offered to the policy beyond smoothing (fling_to_fold for F2F: the image-only heuristic proposes one only when offered; BiMaMa-Net chooses it by its own head)"}
  action_timeout_s: {default: 120.0, doc: "robot seconds one action may take"}
root:
  type: Selector
  name: Smooth
  memory: true
  children:
    - type: Retry
      name: SmoothingLoop
      doc: each FAILURE of Step is one smoothing action taken; at most $horizon of them
      num_failures: $horizon
      child:
        type: Sequence
        name: Step
        memory: true
        children:
          - {type: GoHome, name: HomeBeforeLook}
          - {type: CaptureObservation, name: Capture, observation: "{observation}"}
          - {type: SegmentGarment, name: Segment, observation: "{observation}", mask: "{mask}",
             coverage: "{coverage}"}
          - {type: AskPolicy, name: AskPolicy, observation: "{observation}", mask: "{mask}", action: "{action}",
             offer: $offer}
          - type: Selector
            name: DoneOrAct
            memory: true
            children:
              - {type: CheckSufficientlySmoothed, name: IsSufficientlySmoothed, action: "{action}",
                 coverage: "{coverage}"}
              - type: Sequence
                name: ActThenLookAgain
                memory: true
                children:
                  - {type: CountStep, name: CountStep, horizon: $horizon, steps: "{steps}"}
                  - type: Timeout
                    name: ActionTimeout
                    duration_s: $action_timeout_s
                    child:
                      type: Selector
                      name: Act
                      memory: true
                      children:
                        - type: Sequence
                          name: MoveCloser
                          memory: true
                          children:
                            - {type: GarmentTooFar, name: IsTooFar, observation: "{observation}", mask: "{mask}"}
                            - {type: PlanMoveCloser, name: PlanMoveCloser, observation: "{observation}",
                               mask: "{mask}", action: "{move_action}"}
                            - {type: RunPrimitive, name: RunMove, action: "{move_action}", primitive: move,
                               result: "{result}"}
                        - type: Selector
                          name: ExecuteWithFallbacks
                          memory: true
                          children:
                            - {type: RunPrimitive, name: Execute, action: "{action}", result: "{result}"}
                            - type: Sequence
                              name: OnGraspFailure
                              memory: true
                              children:
                                - {type: IsOutcome, name: IfGraspFailed, result: "{result}", outcomes: grasp_failed}
                                - type: Retry
                                  name: GraspRetries
                                  num_failures: $grasp_retries
                                  child: {type: RunPrimitive, name: RetryGrasp, action: "{action}",
                                          result: "{result}"}
                            - type: Sequence
                              name: OnUnreachable
                              memory: true
                              children:
                                - {type: IsOutcome, name: IfUnreachable, result: "{result}",
                                   outcomes: "unreachable,collision"}
                                - type: Retry
                                  name: NextBestCandidates
                                  num_failures: $candidates
                                  child:
                                    type: Sequence
                                    name: TryNextBest
                                    memory: true
                                    children:
                                      - {type: NextCandidate, name: NextCandidate, action: "{action}",
                                         next_action: "{action}"}
                                      - {type: RunPrimitive, name: ExecuteNextBest, action: "{action}",
                                         result: "{result}"}
                            - type: Sequence
                              name: FlingInsteadOfUnreachableF2F
                              doc: the reference re-predicts a fling when no fling-to-fold candidate is executable
                              memory: true
                              children:
                                - {type: IsOutcome, name: IfF2FUnreachable, result: "{result}",
                                   outcomes: "unreachable,collision", primitives: fling_to_fold}
                                - {type: AskPolicy, name: AskForFling, observation: "{observation}", mask: "{mask}",
                                   primitive: fling, action: "{action}"}
                                - {type: RunPrimitive, name: ExecuteFling, action: "{action}", result: "{result}"}
                            - type: Sequence
                              name: OnUnstableCloth
                              doc: the simulated cloth blew up (watchdog); go on from a fresh crumpled scene
                              memory: true
                              children:
                                - {type: IsOutcome, name: IfClothUnstable, result: "{result}",
                                   outcomes: cloth_unstable}
                                - {type: GoHome, name: HomeBeforeReset}
                                - {type: ResetGarment, name: ResetUnstableCloth}
                            - type: Sequence
                              name: MoveToCentreFallback
                              memory: true
                              children:
                                - {type: IsOutcome, name: IfStillUnreachable, result: "{result}",
                                   outcomes: "unreachable,collision"}
                                - {type: PlanMoveCloser, name: PlanMoveToCentre, observation: "{observation}",
                                   mask: "{mask}", action: "{move_action}"}
                                - {type: RunPrimitive, name: RunMoveToCentre, action: "{move_action}",
                                   primitive: move, result: "{result}"}
                  - {type: IsOutcome, name: IsExitPrimitive, result: "{result}", outcomes: ok,
                     primitives: $exit_after}
    - type: Sequence
      name: LastLook
      doc: after the horizon, one more observation may still say Sufficiently Smoothed (as the reference does)
      memory: true
      children:
        - {type: GoHome, name: HomeBeforeLastLook}
        - {type: CaptureObservation, name: CaptureLast, observation: "{observation}"}
        - {type: SegmentGarment, name: SegmentLast, observation: "{observation}", mask: "{mask}",
           coverage: "{coverage}"}
        - {type: AskPolicy, name: AskPolicyLast, observation: "{observation}", mask: "{mask}", action: "{action}"}
        - {type: CheckSufficientlySmoothed, name: IsSmoothedAtLast, action: "{action}", coverage: "{coverage}"}
    - {type: HorizonReached, name: HorizonReached, horizon: $horizon}
