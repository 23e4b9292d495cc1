# docs/model.md §5: r = alpha v + beta n, as the study prints them (+beta rewards activation; beta<0 makes it a cost)
objective: study
alpha: 10.0
beta: 0.33
