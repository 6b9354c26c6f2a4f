# Eq. 19: target actor soft-updated every FA updates, target critic every FQ (FQ < FA).
kind: periodic
