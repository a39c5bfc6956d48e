# LfGP's weighted scheduler: the main operator half of the time, the others share the rest.
name: weighted
main: stack
main_prob: 0.5
period: null
