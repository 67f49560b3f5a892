"""Zero-order Sugeno fuzzy inference for the helicopter controllers (paper section 3).

    SugenoFIS(inputs, consequents).evaluate(x)      x: (k,) -> float, (B, k) -> (B,)
    SugenoFIS(...).evaluate_one([x1, ..., xk])      one vector of plain floats -> float (the loop)
    InputVariable.uniform(name, lo, hi, n)          triangular partition with shoulder ends
    builder.main(argv)                              ``companion fuzzy build ...``

The engine takes plain numbers; the rule-base files (``configs/fuzzy/*.yaml``) are read by the
config side, :mod:`companion.config.rule_base` (``load_rule_base``, ``load_rule_bases``).
"""

from companion.fuzzy.engine import Gaussian, InputVariable, SugenoFIS, Triangular

__all__ = ["Gaussian", "InputVariable", "SugenoFIS", "Triangular"]
