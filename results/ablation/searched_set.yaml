description: best set of networks_ablation.py search --n 8 --trials 9 --seed 0 (trial
  3, help score 1.25)
p: 0.011519
predefined_time: 3.9874
a:
- 29.617
- 27.4658
- 7.0503
lambda:
- 0.8941
- 1.1624
- 0.1468
