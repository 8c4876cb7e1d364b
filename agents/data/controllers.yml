source: rover-soil tune --episodes 200 --seed 1000 (training env seeds only)
controllers:
  pump:
    push: 1.0
    pull: 1.0
    margin: 0.01
  capacity-pump:
    pull: 1.0
    margin: 0.01
    safety: 0.97
    hold: 0.5
training_scores:
  pump:
    train_success_rate: 0.85
    train_median_time_s: 0.66
  capacity-pump:
    train_success_rate: 0.865
    train_median_time_s: 0.66
