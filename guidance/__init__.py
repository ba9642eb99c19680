"""The paper's control laws on SE(2): tracking (Theorem 1), adjoint orbits (Props 1-4)
and tree formations (Prop 5, Theorem 2), as pure functions."""
