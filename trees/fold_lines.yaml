tree: fold_lines
doc: >
  Register the fold instruction on the current mask, then fold its lines one after another; each line is planned
  on a fresh image of the (partly folded) garment, with the lines fixed by the first registration.
params:
  instruction: {default: "", doc: "instruction name ('' = the episode's garment)"}
  max_fold_lines: {default: 6, doc: "upper bound on lines in one instruction"}
  fold_retries: {default: 2, doc: "retries of a fold line after a grasp failure"}
root:
  type: Sequence
  name: FoldLines
  memory: true
  children:
    - {type: GoHome, name: HomeBeforeFold}
    - {type: CaptureObservation, name: CaptureForFold, observation: "{observation}"}
    - {type: SegmentGarment, name: SegmentForFold, observation: "{observation}", mask: "{mask}",
       coverage: "{coverage}"}
    - {type: RegisterInstruction, name: RegisterInstruction, observation: "{observation}", mask: "{mask}",
       instruction: $instruction, registration: "{registration}", fold_index: "{fold_index}"}
    - type: Repeat
      name: FoldEachLine
      num_success: $max_fold_lines
      child:
        type: Selector
        name: DoneOrFoldNext
        memory: true
        children:
          - {type: AllLinesFolded, name: AllLinesFolded, registration: "{registration}", fold_index: "{fold_index}"}
          - type: Sequence
            name: FoldNextLine
            memory: true
            children:
              - {type: GoHome, name: HomeBeforeLine}
              - {type: CaptureObservation, name: CaptureLine, observation: "{observation}"}
              - {type: SegmentGarment, name: SegmentLine, observation: "{observation}", mask: "{mask}",
                 coverage: "{coverage}"}
              - {type: PlanFoldLine, name: PlanFoldLine, registration: "{registration}", fold_index: "{fold_index}",
                 observation: "{observation}", mask: "{mask}", action: "{fold_action}"}
              - type: Selector
                name: FoldWithFallbacks
                memory: true
                children:
                  - {type: RunPrimitive, name: Fold, action: "{fold_action}", primitive: fold, result: "{fold_result}"}
                  - type: Sequence
                    name: OnFoldGraspFailure
                    memory: true
                    children:
                      - {type: IsOutcome, name: IfFoldGraspFailed, result: "{fold_result}", outcomes: grasp_failed}
                      - type: Retry
                        name: FoldRetries
                        num_failures: $fold_retries
                        child: {type: RunPrimitive, name: RetryFold, action: "{fold_action}", primitive: fold,
                                result: "{fold_result}"}
                  - type: Sequence
                    name: OnFoldUnreachable
                    doc: a bimanual fold one arm cannot reach is tried with one arm (middle, then each pick)
                    memory: true
                    children:
                      - {type: IsOutcome, name: IfFoldUnreachable, result: "{fold_result}",
                         outcomes: "unreachable,collision"}
                      - type: Retry
                        name: SingleArmFolds
                        num_failures: 3
                        child:
                          type: Sequence
                          name: TrySingleArm
                          memory: true
                          children:
                            - {type: NextCandidate, name: NextFoldCandidate, action: "{fold_action}",
                               next_action: "{fold_action}"}
                            - {type: RunPrimitive, name: FoldOneArm, action: "{fold_action}", primitive: fold,
                               result: "{fold_result}"}
              - {type: AdvanceFoldLine, name: AdvanceFoldLine, fold_index: "{fold_index}",
                 next_index: "{fold_index}"}
    - {type: AllLinesFolded, name: CheckAllFolded, registration: "{registration}", fold_index: "{fold_index}"}
    - {type: RecordMetrics, name: RecordFolded, event: folded}
