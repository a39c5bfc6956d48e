# One operator throughout (single-operator evaluation).
name: fixed
operator: reach
period: null
