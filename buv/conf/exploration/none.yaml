# No added noise (Table I method 5; SAC explores through its own stochastic policy).
kind: none
