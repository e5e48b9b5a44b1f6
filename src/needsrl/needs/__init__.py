"""ERG needs (Eqs. 1-5), need shares and the rewards built from them (Eqs. 6-7)."""

from needsrl.needs.erg import (
    existence_need,
    need_shares,
    needs_reward,
    target_deficits,
    target_growth_need,
    target_relatedness_need,
    target_reward,
    team_deficits,
    team_growth_need,
    team_relatedness_need,
)

__all__ = [
    "existence_need",
    "need_shares",
    "needs_reward",
    "target_deficits",
    "target_growth_need",
    "target_relatedness_need",
    "target_reward",
    "team_deficits",
    "team_growth_need",
    "team_relatedness_need",
]
