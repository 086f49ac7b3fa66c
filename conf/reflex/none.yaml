# reflex=none: no reflex; the behaviour alone drives (the baseline of experiment=reflex_control)
name: none
predictions: []
