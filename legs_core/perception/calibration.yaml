# Fitted by `legs eval grounding --fit`; see legs_core/perception/calibration.py.
provenance:
  fitted: '2026-12-15T19:22:15+00:00'
  git_commit: 100f04b57874bf09e4f64c23639d0b1bd833149d
  command: legs eval grounding --labels tests/perception/data/grounding_labels/pointing.yaml --rendered 100 --fit
    legs_core/perception/calibration.yaml --reliability tests/perception/data/grounding_labels/reliability.png
  labels: tests/perception/data/grounding_labels/pointing.yaml
  labels_sha256: 1ffeb960ad9fe084261389e58ab911a1ccabe6b9e47bbc68c2ccd661c6d90795
  rendered:
    fit_seeds:
    - 0
    - 100
    held_out_seeds:
    - 1000
    - 1050
  fitted_on: the fit split only; the results below are for every split
  counts:
    real/fit:
      frames: 1
      instructions: 32
      marks: 640
    real/held_out:
      frames: 2
      instructions: 64
      marks: 1280
    rendered/fit:
      frames: 100
      instructions: 663
      marks: 10482
    rendered/held_out:
      frames: 50
      instructions: 342
      marks: 5389
  results:
  - group: real/all/ambiguous
    n: 18
    top1: 0.8889
    separated: 0.7222
    mean_referent: 0.8
    mean_other: 0.2289
    mean_gap: 0.5712
    within_spread: 0.8889
    ece: 0.0132
  - group: real/all/unambiguous
    n: 78
    top1: 0.9359
    separated: 0.8718
    mean_referent: 0.8465
    mean_other: 0.1283
    mean_gap: 0.7183
    within_spread: 1.0
    ece: 0.0104
  - group: real/fit/ambiguous
    n: 6
    top1: 0.6667
    separated: 0.3333
    mean_referent: 0.6575
    mean_other: 0.5645
    mean_gap: 0.093
    within_spread: 0.6667
    ece: 0.0405
  - group: real/fit/unambiguous
    n: 26
    top1: 0.8077
    separated: 0.7308
    mean_referent: 0.7616
    mean_other: 0.2521
    mean_gap: 0.5096
    within_spread: 1.0
    ece: 0.0197
  - group: real/held_out/ambiguous
    n: 12
    top1: 1.0
    separated: 0.9167
    mean_referent: 0.8713
    mean_other: 0.0611
    mean_gap: 0.8102
    within_spread: 1.0
    ece: 0.0224
  - group: real/held_out/unambiguous
    n: 52
    top1: 1.0
    separated: 0.9423
    mean_referent: 0.889
    mean_other: 0.0664
    mean_gap: 0.8226
    within_spread: 1.0
    ece: 0.0108
  - group: rendered/all/ambiguous
    n: 203
    top1: 0.9704
    separated: 0.4286
    mean_referent: 0.726
    mean_other: 0.204
    mean_gap: 0.522
    within_spread: 0.6453
    ece: 0.0217
  - group: rendered/all/unambiguous
    n: 802
    top1: 0.8105
    separated: 0.5499
    mean_referent: 0.7072
    mean_other: 0.2257
    mean_gap: 0.4815
    within_spread: 1.0
    ece: 0.0089
  - group: rendered/fit/ambiguous
    n: 138
    top1: 0.971
    separated: 0.4058
    mean_referent: 0.7172
    mean_other: 0.2077
    mean_gap: 0.5095
    within_spread: 0.6159
    ece: 0.0216
  - group: rendered/fit/unambiguous
    n: 525
    top1: 0.7962
    separated: 0.5524
    mean_referent: 0.6972
    mean_other: 0.2223
    mean_gap: 0.475
    within_spread: 1.0
    ece: 0.0099
  - group: rendered/held_out/ambiguous
    n: 65
    top1: 0.9692
    separated: 0.4769
    mean_referent: 0.7446
    mean_other: 0.1959
    mean_gap: 0.5487
    within_spread: 0.7077
    ece: 0.0231
  - group: rendered/held_out/unambiguous
    n: 277
    top1: 0.8375
    separated: 0.5451
    mean_referent: 0.7262
    mean_other: 0.2324
    mean_gap: 0.4938
    within_spread: 1.0
    ece: 0.0084
kind:
  classes:
  - object
  - door
  - window
  - furniture
  - background
  mean:
  - -2.274516
  - 0.903075
  - 0.167102
  - 45.736326
  - 0.336238
  - 0.607771
  - 0.174653
  - 0.626821
  - 0.497561
  - -0.135304
  - -2.236394
  - 0.473776
  scale:
  - 0.685582
  - 0.122133
  - 1.058308
  - 29.472593
  - 0.269155
  - 0.279632
  - 0.379671
  - 0.248464
  - 0.414882
  - 0.289657
  - 0.83922
  - 0.270634
  coef:
  - - -0.264315
    - 0.057584
    - 0.29261
    - 0.578759
    - 0.869671
    - 0.167245
    - -1.188862
    - -1.43489
    - 0.214256
    - 0.012272
    - 0.263655
    - 5.079683
  - - -0.072199
    - 0.057825
    - -0.057755
    - -0.298802
    - 0.111139
    - -0.353715
    - 0.286464
    - 1.363991
    - 0.255297
    - -0.176194
    - -0.283481
    - -2.859697
  - - 0.362591
    - 0.007862
    - -0.72369
    - 0.552245
    - -0.133392
    - 1.575746
    - 0.244292
    - -1.079012
    - -1.387356
    - 0.135918
    - 0.789204
    - -0.067304
  - - -0.155625
    - 0.038433
    - 0.540195
    - -0.860149
    - -0.06518
    - -0.374215
    - -0.227999
    - 0.413232
    - 0.651247
    - -0.138688
    - 0.093781
    - -1.392784
  - - 0.129548
    - -0.161703
    - -0.05136
    - 0.027948
    - -0.782239
    - -1.015061
    - 0.886105
    - 0.736679
    - 0.266555
    - 0.166693
    - -0.863159
    - -0.759897
  intercept:
  - -0.278344
  - -0.117235
  - -1.162266
  - -0.753549
  - 2.311394
noun_phrase:
  coef:
  - 1.525341
  - 1.624182
  - 1.805178
  intercept: 3.382665
referent:
  coef:
  - 0.79437
  - 1.825594
  - 3.304035
  - 0.006992
  intercept: -1.085072
