"""Model selection: folds by pulse, BIC, and the simpler model within noise."""

import math

import numpy as np

from lasersim.model_selection import bic, choose_model, pulse_folds


def test_folds_never_split_a_pulse():
    pulses = np.repeat([7, 3, 9, 1, 4, 12, 5], 10)
    folds = pulse_folds(pulses, 5)
    for pulse in np.unique(pulses):
        assert len(set(folds[pulses == pulse])) == 1
    assert sorted(set(folds)) == [0, 1, 2, 3, 4]
    assert pulse_folds(np.zeros(10, dtype=int)) is None
    assert sorted(set(pulse_folds(np.repeat([0, 1], 3)))) == [0, 1]


def test_bic_is_the_gaussian_formula():
    residuals = np.array([0.1, -0.2, 0.3, 0.0])
    assert bic(residuals, 2) == 4 * math.log(0.14 / 4) + 2 * math.log(4)


def test_simpler_model_is_chosen_within_noise_and_a_better_one_beyond():
    rng = np.random.default_rng(0)
    pulses = np.repeat(np.arange(20), 50)
    noise = rng.normal(size=1000)
    n_parameters = {"simple": 2, "flexible": 12}
    bics = {"simple": 0.0, "flexible": 0.0}
    # The flexible model is better only by a hair: noise.
    close = {"simple": noise, "flexible": noise * 0.999 + 0.01 * rng.normal(size=1000)}
    assert choose_model(close, n_parameters, bics, pulses) == "simple"
    # Clearly better on every pulse.
    far = {"simple": noise + 0.5, "flexible": noise}
    assert choose_model(far, n_parameters, bics, pulses) == "flexible"
    # Without held-out errors, the lowest BIC.
    assert choose_model({"simple": None, "flexible": None}, n_parameters, {"simple": 3.0, "flexible": 1.0},
                        pulses) == "flexible"
