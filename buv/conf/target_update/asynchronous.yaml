# Eq. 19's asynchronous target updates as Table I's methods 3, 4 and 5 use them (the one definition
# of conf/experiment/method3.yaml, method4.yaml and method5.yaml). The periods make it a treatment,
# not a relabelled soft update: with periodic.yaml's FA=2, FQ=1 and tau=0.005 the target actor's
# time constant is FA/tau = 400 updates against the critic's 200, a 2x lag that is nearly method
# 1's soft update (200 and 200). FA=10 makes the target actor lag the critic's target tenfold
# (2,000 against 200 updates; ~4.5% of the default run's ~44k updates), which is the asynchrony
# eq. 19 names ("FQ < FA"), while the critic's target keeps method 1's time constant so that only
# the asynchrony differs.
kind: periodic
fa: 10   # FA, eq. 19 [actor updates]: target actor time constant FA/tau = 2,000 updates
fq: 1    # FQ, eq. 19 [critic updates]: the critic's target as in method 1 (1/tau = 200)
