# No supervision: the actor (plus exploration noise) acts from the first learning step.
enabled: false
pro0: 0.0
