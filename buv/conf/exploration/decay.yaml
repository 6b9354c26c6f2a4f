# Eq. 20: Gaussian noise with std c_t = max(c0 decay^t, floor) on the actor's action.
kind: decay
