# Sec. IV of the paper, first tests: the Fig. 2 architecture on square pulses with primaries that see a history of
# their signal (so they predict, not only chase), and a secondary layer on the primaries' outputs.
name: pulses_history
layers:
  - name: primary_s1
    features: {signals: [{name: s1, tiles: 1}], tilings: 1, history: 12}
    groups: [{name: primary_s1, target: s1, timescales: [2, 4, 8, 10]}]
  - name: primary_s2
    features: {signals: [{name: s2, tiles: 1}], tilings: 1, history: 12}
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
