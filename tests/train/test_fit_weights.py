"""The settings that keep "always option 1" from being the training optimum, and the held-out
choice metric, checked on hand-made tensors (no model): example weights by chosen number, the
chosen number's extra loss weight, and the number grammar-greedy decoding writes."""

from __future__ import annotations

import itertools

import pytest
import torch
from pydantic import ValidationError

from escagent.train.examples import Encoded, FitError, choice_weights
from escagent.train.fit import FitConfig, learning_rate, prepare
from escagent.train.stack import baselines, condition_baselines, predicted_choices
from escagent.types import TrainExample


def item(
    choice: int, options: int = 12, condition: str = "", advised: int | None = None
) -> Encoded:
    return Encoded(
        [2, 5], [7, 8, 9], choice, options, "lvl", 1, condition=condition, advised=advised
    )


def test_balance_gives_every_chosen_number_the_same_total_weight() -> None:
    choices = [1, 1, 1, 2]
    assert choice_weights(choices, 0.0) == [1.0, 1.0, 1.0, 1.0]
    weights = choice_weights(choices, 1.0)
    assert sum(weights) == pytest.approx(len(choices))  # mean 1
    assert sum(weights[:3]) == pytest.approx(weights[3])  # option 1 as a whole = option 2
    half = choice_weights(choices, 0.5)
    assert weights[0] < half[0] < 1.0
    assert choice_weights([], 1.0) == []


def test_new_settings_are_validated() -> None:
    assert FitConfig(choice_weight=5, balance=0.5).choice_weight == 5
    with pytest.raises(ValidationError):
        FitConfig(balance=1.5)
    with pytest.raises(ValidationError):
        FitConfig(choice_weight=0)


DIGITS = {str(d): 100 + d for d in range(10)}
ENDS = [200, 201]


def logits(first: dict[str, float], after: dict[str, float]) -> torch.Tensor:
    row = torch.zeros(2, 300)
    for d, v in first.items():
        row[0, DIGITS[d]] = v
    for d, v in after.items():
        row[1, ENDS[0] if d == "," else DIGITS[d]] = v
    return row


def test_predicted_choices_follow_the_grammar() -> None:
    # expert 1 of 12: "1" then "," -> 1; "1" then "1" -> 11 (a miss); first digit "3" -> 3
    rows = torch.stack(
        [
            logits({"1": 5, "3": 1}, {",": 4, "1": 1}),
            logits({"1": 5}, {",": 1, "1": 4}),
            logits({"3": 5, "1": 1}, {}),
            logits({"1": 5}, {"2": 3, "0": 1, ",": 2}),  # expert 12 -> 12
            logits({"9": 9, "1": 1}, {}),  # 9 is not on a 4-option menu: its digit is not allowed
        ]
    )
    items = [item(1), item(1), item(1), item(12), item(1, options=4)]
    assert predicted_choices(rows, items, DIGITS, ENDS) == [1, 11, 3, 12, 1]


def test_baselines_on_the_held_out_decisions() -> None:
    held = [item(1, 2), item(2, 2), item(2, 4), item(3, 4)]
    base = baselines(held, [item(1), item(1), item(2)])
    assert base["always_1"] == 0.25 and base["train_majority"] == 0.25
    assert base["train_majority_number"] == 1 and base["heldout_majority"] == 0.5
    assert base["uniform_random"] == pytest.approx((0.5 + 0.5 + 0.25 + 0.25) / 4)


def test_copying_the_advice_is_a_baseline_of_its_own() -> None:
    # two decisions with advice (one follows it), two without (one is option 1)
    held = [
        item(3, 4, "discovered", advised=3),
        item(2, 4, "discovered", advised=1),
        item(1, 2, "none"),
        item(2, 2, "none"),
    ]
    base = baselines(held, held)
    assert base["follow_advice"] == 0.5  # 3 (advised) and 1 (no advice: option 1)
    assert base["advice_named"] == 0.5
    table = condition_baselines(held, held)
    assert set(table) == {"discovered", "none"}
    assert table["discovered"]["decisions"] == 2
    assert table["discovered"]["follow_advice"] == 0.5 and table["discovered"]["always_1"] == 0
    assert table["none"]["advice_named"] == 0 and table["none"]["always_1"] == 0.5


def test_a_condition_missing_from_the_data_is_refused() -> None:
    example = TrainExample(
        messages=[], reply="", level="a", signature="s", condition="gold", expert="oracle",
        history=1, seed=0, turn=0, choice=1, options=2,
    )  # fmt: skip
    with pytest.raises(FitError, match=r"condition.*none.*holds gold"):
        prepare([example], None, FitConfig(conditions=("none",)))


def test_the_learning_rate_warms_up_then_stays_or_falls_along_a_cosine() -> None:
    constant = FitConfig(lr=1e-3, warmup=4, steps=20)
    assert [learning_rate(constant, s) for s in range(4)] == pytest.approx(
        [2.5e-4, 5e-4, 7.5e-4, 1e-3]
    )
    assert {learning_rate(constant, s) for s in range(4, 20)} == {1e-3}
    falling = constant.model_copy(update={"decay_to": 0.1})
    rates = [learning_rate(falling, s) for s in range(20)]
    assert rates[:4] == pytest.approx([2.5e-4, 5e-4, 7.5e-4, 1e-3])  # the same warm-up
    assert rates[4] == pytest.approx(1e-3) and rates[19] == pytest.approx(1e-4)
    assert all(a > b for a, b in itertools.pairwise(rates[4:]))  # falls every step
    middle = 4 + (19 - 4) / 2  # a cosine is halfway down halfway through
    assert learning_rate(falling, int(middle)) > 5.5e-4 > learning_rate(falling, int(middle) + 1)
    assert learning_rate(falling.model_copy(update={"steps": 5}), 4) == pytest.approx(1e-4)
    with pytest.raises(ValidationError):
        FitConfig(decay_to=1.5)


def test_a_falling_learning_rate_ties_a_checkpoint_to_its_step_count() -> None:
    from escagent.train.fit import _fingerprint

    train, held = [item(1), item(2)], [item(3)]
    constant, falling = FitConfig(steps=10), FitConfig(steps=10, decay_to=0.1)
    more = {"steps": 20, "threads": 1, "checkpoint_every": 3}
    # a constant rate may be resumed with more steps; a cosine's fall depends on them
    assert _fingerprint(constant, train, held) == _fingerprint(
        constant.model_copy(update=more), train, held
    )
    assert _fingerprint(falling, train, held) != _fingerprint(
        falling.model_copy(update=more), train, held
    )
    assert _fingerprint(falling, train, held) != _fingerprint(constant, train, held)


def test_mixed_batches_cover_every_example_once_an_epoch_and_mix_lengths() -> None:
    from escagent.train.examples import step_batches

    items = [Encoded([2] * n, [7, 8], 1, 3, "lvl", 1) for n in range(1, 13)]  # lengths 3..14
    for grouping in ("length", "mixed"):
        plan = step_batches(items, 4, 9, seed=0, grouping=grouping)  # 3 epochs of 3 batches
        assert len(plan) == 9
        for epoch in range(3):
            seen = sorted(i for batch in plan[3 * epoch : 3 * epoch + 3] for i in batch)
            assert seen == list(range(12))
        assert plan == step_batches(items, 4, 9, seed=0, grouping=grouping)  # resumable
    by_length = {tuple(b) for b in step_batches(items, 4, 9, 0, "length")}
    assert by_length == {(0, 1, 2, 3), (4, 5, 6, 7), (8, 9, 10, 11)}  # always the same groups
    mixed = step_batches(items, 4, 9, 0, "mixed")
    assert {tuple(sorted(b)) for b in mixed} - by_length  # groups cut across lengths
    assert mixed[:3] != mixed[3:6]  # a fresh shuffle each epoch
    with pytest.raises(FitError, match="unknown grouping"):
        step_batches(items, 4, 9, 0, "alphabetical")
    with pytest.raises(ValidationError):
        FitConfig(grouping="alphabetical")
