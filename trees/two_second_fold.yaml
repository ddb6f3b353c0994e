tree: two_second_fold
doc: The paper's 2-second fold. Smooth, register the '2s' template, then one fast bimanual fold primitive.
params:
  horizon: {default: 10, doc: "H"}
  instruction: {default: "2s", doc: "the 2-second-fold template"}
  fold_retries: {default: 2, doc: "retries of the 2-second fold after a grasp failure"}
root:
  type: Sequence
  name: TwoSecondFold
  memory: true
  children:
    - type: Include
      file: smooth.yaml
      name: Smooth
      remap: {observation: observation, mask: mask, coverage: coverage, action: action, steps: steps}
      params: {horizon: $horizon}
    - {type: GoHome, name: HomeBeforeFold}
    - {type: CaptureObservation, name: CaptureForFold, observation: "{observation}"}
    - {type: SegmentGarment, name: SegmentForFold, observation: "{observation}", mask: "{mask}",
       coverage: "{coverage}"}
    - {type: RegisterInstruction, name: Register2s, observation: "{observation}", mask: "{mask}",
       instruction: $instruction, registration: "{registration}", fold_index: "{fold_index}"}
    - {type: PlanFoldLine, name: Plan2sFold, registration: "{registration}", fold_index: "{fold_index}",
       observation: "{observation}", mask: "{mask}", action: "{fold_action}"}
    - type: Selector
      name: TwoSecondFoldOrShift
      memory: true
      children:
        - {type: RunPrimitive, name: TwoSecondFold, action: "{fold_action}", primitive: two_second_fold,
           result: "{fold_result}"}
        - type: Sequence
          name: On2sGraspFailure
          doc: >
            a grasp or hold of the fold failed (p1, the pinch, the regrasp, or the shirt slipping while it hangs):
            look again, register and plan on the fresh image, and fold again
          memory: true
          children:
            - {type: IsOutcome, name: If2sGraspFailed, result: "{fold_result}", outcomes: grasp_failed}
            - type: Retry
              name: TwoSecondRetries
              num_failures: $fold_retries
              child:
                type: Sequence
                name: Retry2sFromFreshImage
                memory: true
                children:
                  - {type: IsOutcome, name: If2sStillGraspFailed, result: "{fold_result}", outcomes: grasp_failed}
                  - {type: GoHome, name: HomeBeforeRetry2s}
                  - {type: CaptureObservation, name: CaptureRetry2s, observation: "{observation}"}
                  - {type: SegmentGarment, name: SegmentRetry2s, observation: "{observation}", mask: "{mask}",
                     coverage: "{coverage}"}
                  - {type: RegisterInstruction, name: Register2sRetry, observation: "{observation}", mask: "{mask}",
                     instruction: $instruction, registration: "{registration}", fold_index: "{fold_index}"}
                  - {type: PlanFoldLine, name: Plan2sFoldRetry, registration: "{registration}",
                     fold_index: "{fold_index}", observation: "{observation}", mask: "{mask}", action: "{fold_action}"}
                  - {type: RunPrimitive, name: TwoSecondFoldRetry, action: "{fold_action}", primitive: two_second_fold,
                     result: "{fold_result}"}
        - type: Sequence
          name: ShiftAndFoldAgain
          doc: >
            the fold did not plan (its grasp or lay-down too near the body or too far): drag the garment along x
            until both lie in reach, then register and plan again on a fresh image
          memory: true
          children:
            - {type: IsOutcome, name: If2sUnreachable, result: "{fold_result}", outcomes: "unreachable,collision"}
            - {type: PlanShiftForFold, name: PlanShiftFor2s, fold_action: "{fold_action}",
               observation: "{observation}", mask: "{mask}", action: "{shift_action}"}
            - {type: RunPrimitive, name: RunShiftFor2s, action: "{shift_action}", primitive: move,
               result: "{move_result}"}
            - {type: GoHome, name: HomeAfterShift}
            - {type: CaptureObservation, name: CaptureAfterShift, observation: "{observation}"}
            - {type: SegmentGarment, name: SegmentAfterShift, observation: "{observation}", mask: "{mask}",
               coverage: "{coverage}"}
            - {type: RegisterInstruction, name: Register2sAgain, observation: "{observation}", mask: "{mask}",
               instruction: $instruction, registration: "{registration}", fold_index: "{fold_index}"}
            - {type: PlanFoldLine, name: Plan2sFoldAgain, registration: "{registration}", fold_index: "{fold_index}",
               observation: "{observation}", mask: "{mask}", action: "{fold_action}"}
            - {type: RunPrimitive, name: TwoSecondFoldAfterShift, action: "{fold_action}",
               primitive: two_second_fold, result: "{fold_result}"}
    - {type: RecordMetrics, name: RecordFolded, event: folded}
