"""Before a run: the fold instruction a tree will fold on a garment loads and asks for nothing the tree switches
off (used by ``python -m executive run`` and the bench's experiment check, before a world opens)."""

from __future__ import annotations

# A tree switches these rules with its own params; an instruction asking for one the tree has off is refused before
# the run rather than silently ignored (InstructionFoldParams field -> tree param).
TREE_SWITCHED = {"side_move_before_fold": "side_move_before_fold", "centre_y_m": "centre_before_fold"}


def check_tree_instruction(garment: str, tree_params: dict, fold_overrides: dict | None = None) -> str:
    """Before a run of a tree with an ``instruction`` param on ``garment``: the instruction it will fold (looked up
    as the facade does) loads, its ``params`` (then ``fold_overrides``) are valid fold settings, and they ask for no
    rule the tree switches off (``TREE_SWITCHED``). Returns the instruction's source; raises InstructionError /
    BadParamsError / ExecutiveError saying which file, key or param."""
    from executive.adapters.perception import PerceptionFacade
    from executive.errors import ExecutiveError
    from skills.instruction_fold import instruction_params

    inst = PerceptionFacade(None, garment=garment).instruction(str(tree_params.get("instruction", "") or ""))
    settings = instruction_params(inst, fold_overrides or None)
    for field_, switch in TREE_SWITCHED.items():
        asked = getattr(settings, field_)
        if switch in tree_params and asked not in (None, False) and not tree_params[switch]:
            where = "fold_settings" if field_ in (fold_overrides or {}) else f"{inst.source}: params"
            raise ExecutiveError(f"{where}.{field_}: {asked!r} asks for a rule this tree switches with its param "
                                 f"{switch} (false here); set that param true or drop the setting")
    return inst.source
