tree: collect
doc: >
  Self-supervised data collection: from a random crumpled scene, act with the policy, compute the reward from the
  coverage change, save the sample; reset the scene whenever the policy says Sufficiently Smoothed.
params:
  actions: {default: 10, doc: "samples per episode"}
  directory: {default: "", doc: "where samples go ('' = count only)"}
root:
  type: Sequence
  name: Collect
  memory: true
  children:
    - {type: ResetGarment, name: ResetAtStart}
    - type: Repeat
      name: CollectSamples
      num_success: $actions
      child:
        type: Sequence
        name: CollectOne
        memory: true
        children:
          - {type: CaptureObservation, name: CaptureBefore, observation: "{before}"}
          - {type: SegmentGarment, name: SegmentBefore, observation: "{before}", mask: "{mask}",
             coverage: "{coverage_before}"}
          - {type: AskPolicy, name: AskPolicy, observation: "{before}", mask: "{mask}", action: "{action}"}
          - type: Selector
            name: ResetOrAct
            memory: true
            children:
              - type: Sequence
                name: SmoothedSoReset
                memory: true
                children:
                  - {type: CheckSufficientlySmoothed, name: IsSufficientlySmoothed, action: "{action}"}
                  - {type: ResetGarment, name: Reset}
              - type: Sequence
                name: ActRewardSave
                memory: true
                children:
                  - type: FailureIsSuccess
                    name: KeepFailedActions
                    child: {type: RunPrimitive, name: Execute, action: "{action}", result: "{result}"}
                  - {type: CaptureObservation, name: CaptureAfter, observation: "{after}"}
                  - {type: SegmentGarment, name: SegmentAfter, observation: "{after}", mask: "{mask}",
                     coverage: "{coverage_after}"}
                  - {type: ComputeReward, name: Reward, coverage_before: "{coverage_before}",
                     coverage_after: "{coverage_after}", reward: "{reward}"}
                  - {type: SaveSample, name: Save, before: "{before}", after: "{after}", action: "{action}",
                     result: "{result}", reward: "{reward}", directory: $directory}
