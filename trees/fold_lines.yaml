tree: fold_lines
doc: >
  Register the fold instruction on the current mask, then fold its lines one after another; each line is planned
  on a fresh image of the (partly folded) garment, with the lines fixed by the first registration (and moved with
  the garment when it is dragged toward the robot before a line). A line is folded again, from a fresh image, while
  more than a quarter of its fold part is still on its side.
params:
  instruction: {default: "", doc: "instruction name ('' = the episode's garment)"}
  prefolded_lines: {default: 0, doc: "lines a primitive has already folded (a fling-to-fold folds the first): the instruction's template folded along them is registered and the remaining lines are folded"}
  max_fold_lines: {default: 6, doc: "upper bound on lines in one instruction"}
  fold_retries: {default: 2, doc: "retries of a fold line after a grasp failure"}
  fold_passes: {default: 3, doc: "folds of one line at most (a one-arm fold may leave part of it behind)"}
  side_move_before_fold: {default: false, doc: "move a side fold (both picks on one side of the body) toward the middle first (measured: helps from flat, not in towel episodes; docs/evaluation.md)"}
  turn_before_fold: {default: true, doc: "turn the garment across the robot before folding when it lies deeper in x than the fold reach (false: fold as it lies)"}
  centre_before_fold: {default: false, doc: "bring the garment's centre to y = 0 before folding (with the turn, or a y-only move when more than 3 cm off; measured: helps from flat, not in towel episodes; docs/evaluation.md)"}
  long_fold_move: {default: true, doc: "before a long fold (its line across the robot) that does not fit the arms' long reach band where it lies (the t-shirt's half), move the garment along x to put the line at x 0.375 m, the band's middle (docs/skills.md)"}
root:
  type: Sequence
  name: FoldLines
  memory: true
  children:
    - {type: GoHome, name: HomeBeforeFold}
    - {type: CaptureObservation, name: CaptureForFold, observation: "{observation}"}
    - {type: SegmentGarment, name: SegmentForFold, observation: "{observation}", mask: "{mask}",
       coverage: "{coverage}"}
    - type: FailureIsSuccess
      name: TurnIfTooDeepForFolding
      doc: >
        a garment lying deeper in x than the arms' fold reach band (a towel along x) is turned about its centre to
        lie across the robot (its centre to x 0.40 m), and with centre_before_fold also to y 0, or, needing no turn,
        moved along y to the middle when more than 3 cm off (labelled turn either way), then seen again; a failed move is seen again too
        (it may have moved the cloth)
      child:
        type: Sequence
        name: TurnForFolding
        memory: true
        children:
          - {type: PlanTurnForFolding, name: PlanTurnForFolding, observation: "{observation}", mask: "{mask}",
             enabled: $turn_before_fold, centre: $centre_before_fold, instruction: $instruction,
             action: "{turn_action}"}
          - type: FailureIsSuccess
            name: SeeAgainAfterAnyTurn
            child: {type: RunPrimitive, name: RunTurnForFolding, action: "{turn_action}", primitive: move,
                    label: turn, result: "{turn_result}"}
          - {type: GoHome, name: HomeAfterTurn}
          - {type: CaptureObservation, name: CaptureAfterTurn, observation: "{observation}"}
          - {type: SegmentGarment, name: SegmentAfterTurn, observation: "{observation}", mask: "{mask}",
             coverage: "{coverage}"}
    - {type: RegisterInstruction, name: RegisterInstruction, observation: "{observation}", mask: "{mask}",
       instruction: $instruction, prefolded: $prefolded_lines, registration: "{registration}",
       fold_index: "{fold_index}"}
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
              - type: FailureIsSuccess
                name: MoveIfTooFarForFolding
                doc: >
                  the reference moves the garment toward the robot before a line when it touches the far edge
                  (unless the instruction's params.move_before_fold is false: the t-shirt's)
                child:
                  type: Sequence
                  name: MoveForFolding
                  memory: true
                  children:
                    - {type: GarmentTooFarForFolding, name: IsTooFarForFolding, observation: "{observation}",
                       mask: "{mask}"}
                    - {type: PlanMoveForFolding, name: PlanMoveForFolding, observation: "{observation}",
                       mask: "{mask}", registration: "{registration}", fold_index: "{fold_index}",
                       action: "{move_action}"}
                    - {type: RunPrimitive, name: RunMoveForFolding, action: "{move_action}", primitive: move,
                       result: "{move_result}"}
                    - {type: ShiftFoldLines, name: LinesFollowTheGarment, registration: "{registration}",
                       fold_index: "{fold_index}", action: "{move_action}", shifted: "{registration}"}
              - type: FailureIsSuccess
                name: MoveAlongXBeforeLongFold
                doc: >
                  a long fold (its line across the robot: the t-shirt's third line, the towel's half fold) that does
                  not fit the arms' long reach band where it lies first moves the garment along x, its line to the
                  band's middle (the t-shirt) or to where it fits; the lines follow it
                child:
                  type: Sequence
                  name: LongFoldMove
                  memory: true
                  children:
                    - {type: PlanLongFoldMove, name: PlanLongFoldMove, observation: "{observation}", mask: "{mask}",
                       registration: "{registration}", fold_index: "{fold_index}", enabled: $long_fold_move,
                       action: "{long_action}"}
                    - {type: RunPrimitive, name: RunLongFoldMove, action: "{long_action}", primitive: move,
                       label: long_fold_move, result: "{move_result}"}
                    - {type: ShiftFoldLines, name: LinesFollowTheLongFoldMove, registration: "{registration}",
                       fold_index: "{fold_index}", action: "{long_action}", shifted: "{registration}"}
              - type: FailureIsSuccess
                name: MoveSidewaysBeforeSideFold
                doc: >
                  a side fold (both picks on one side of the body, the towel's gate folds) first moves the garment
                  toward the middle, y only; the lines follow it. Planned on this line's image: after a move for
                  folding above, that image is from before the move (off by default; docs/evaluation.md)
                child:
                  type: Sequence
                  name: SideMove
                  memory: true
                  children:
                    - {type: PlanSideMoveForFold, name: PlanSideMoveForFold, observation: "{observation}",
                       mask: "{mask}", registration: "{registration}", fold_index: "{fold_index}",
                       enabled: $side_move_before_fold, action: "{side_action}"}
                    - {type: RunPrimitive, name: RunSideMove, action: "{side_action}", primitive: move,
                       label: side_move, result: "{move_result}"}
                    - {type: ShiftFoldLines, name: LinesFollowTheSideMove, registration: "{registration}",
                       fold_index: "{fold_index}", action: "{side_action}", shifted: "{registration}"}
              - type: Retry
                name: FoldPasses
                doc: >
                  each pass starts from home with a fresh image; a one-arm fold can leave a corner on the fold side,
                  which the next pass folds
                num_failures: $fold_passes
                child:
                  type: Sequence
                  name: FoldPass
                  memory: true
                  children:
                    - {type: GoHome, name: HomeBeforePass}
                    - {type: CaptureObservation, name: CapturePass, observation: "{observation}"}
                    - {type: SegmentGarment, name: SegmentPass, observation: "{observation}", mask: "{mask}",
                       coverage: "{coverage}"}
                    - {type: PlanFoldLine, name: PlanFoldLine, registration: "{registration}",
                       fold_index: "{fold_index}", observation: "{observation}", mask: "{mask}",
                       action: "{fold_action}"}
                    - type: Selector
                      name: FoldWithFallbacks
                      memory: true
                      children:
                        - {type: RunPrimitive, name: Fold, action: "{fold_action}", primitive: fold,
                           result: "{fold_result}"}
                        - type: Sequence
                          name: OnFoldGraspFailure
                          memory: true
                          children:
                            - {type: IsOutcome, name: IfFoldGraspFailed, result: "{fold_result}",
                               outcomes: grasp_failed}
                            - type: Retry
                              name: FoldRetries
                              doc: >
                                each retry plans the line again on a fresh image: the failed attempt may have moved
                                the cloth (a fold done one pick after the other can miss the second pick)
                              num_failures: $fold_retries
                              child:
                                type: Sequence
                                name: RetryFoldFromFreshImage
                                memory: true
                                children:
                                  - {type: IsOutcome, name: IfStillGraspFailed, result: "{fold_result}",
                                     outcomes: grasp_failed, doc: "a replanned fold refused (unreachable) is not
                                     retried identically: the fallbacks below take it"}
                                  - {type: GoHome, name: HomeBeforeRetry}
                                  - {type: CaptureObservation, name: CaptureRetry, observation: "{observation}"}
                                  - {type: SegmentGarment, name: SegmentRetry, observation: "{observation}",
                                     mask: "{mask}", coverage: "{coverage}"}
                                  - {type: PlanFoldLine, name: ReplanFoldLine, registration: "{registration}",
                                     fold_index: "{fold_index}", observation: "{observation}", mask: "{mask}",
                                     action: "{fold_action}"}
                                  - {type: RunPrimitive, name: RetryFold, action: "{fold_action}", primitive: fold,
                                     result: "{fold_result}"}
                        - type: Sequence
                          name: OnFoldUnreachable
                          doc: >
                            a bimanual fold the arms cannot reach together is tried with one arm: at the fold part's
                            edge between the picks, then at each pick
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
                        - type: Sequence
                          name: ShiftWhenUnreachable
                          doc: >
                            no candidate planned: drag the garment 5 cm toward the robot (a pick too far) or away (a
                            place too near); the lines follow it and the next pass folds from a fresh image
                          memory: true
                          children:
                            - {type: IsOutcome, name: IfStillUnreachable, result: "{fold_result}",
                               outcomes: "unreachable,collision"}
                            - {type: PlanShiftForFold, name: PlanShiftForFold, fold_action: "{fold_action}",
                               observation: "{observation}", mask: "{mask}", registration: "{registration}",
                               action: "{shift_action}"}
                            - {type: RunPrimitive, name: RunShift, action: "{shift_action}", primitive: move,
                               result: "{move_result}"}
                            - {type: ShiftFoldLines, name: LinesFollowTheShift, registration: "{registration}",
                               fold_index: "{fold_index}", action: "{shift_action}", shifted: "{registration}"}
                    - {type: GoHome, name: HomeAfterFold}
                    - {type: CaptureObservation, name: CaptureAfterFold, observation: "{observation}"}
                    - {type: SegmentGarment, name: SegmentAfterFold, observation: "{observation}", mask: "{mask}",
                       coverage: "{coverage}"}
                    - {type: LineFolded, name: LineFolded, registration: "{registration}", fold_index: "{fold_index}",
                       observation: "{observation}", mask: "{mask}"}
              - {type: AdvanceFoldLine, name: AdvanceFoldLine, fold_index: "{fold_index}",
                 next_index: "{fold_index}"}
    - {type: AllLinesFolded, name: CheckAllFolded, registration: "{registration}", fold_index: "{fold_index}"}
    - {type: RecordMetrics, name: RecordFolded, event: folded}
