# Sec. IV.B of the paper: weak predictors boosted into a strong one.
# GVF1 (S1) and GVF2 (S2) at 2, 4, 8, 10 steps on impoverished features phi = [1, S, 1 - S]; their outputs, tile coded
# individually and in pairs, are the only inputs of GVF3 (S3 at 4 steps).  A weak GVF for S3 on [1, S3, 1 - S3]
# is the reference, so the boosting is measured, not assumed.
name: pulses_boosting
layers:
  - name: primary_s1
    features: {signals: [{name: s1, tiles: 1}], tilings: 1, history: 0}
    groups: [{name: primary_s1, target: s1, timescales: [2, 4, 8, 10]}]
  - name: primary_s2
    features: {signals: [{name: s2, tiles: 1}], tilings: 1, history: 0}
    groups: [{name: primary_s2, target: s2, timescales: [2, 4, 8, 10]}]
  - name: weak_s3
    features: {signals: [{name: s3, tiles: 1}], tilings: 1, history: 0}
    groups: [{name: weak_s3, target: s3, timescales: [4]}]
  - name: strong_s3
    features:
      signals:
        - {name: primary_s1_2}
        - {name: primary_s1_4}
        - {name: primary_s1_8}
        - {name: primary_s1_10}
        - {name: primary_s2_2}
        - {name: primary_s2_4}
        - {name: primary_s2_8}
        - {name: primary_s2_10}
      all_pairs: true
      history: 0
    groups: [{name: strong_s3, target: s3, timescales: [4]}]
