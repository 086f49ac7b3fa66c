# @package _global_
# Predictions that act (Pavlovian control): a Create 2 wanders in the obstacle room box_room; a reflex backs off and
# turns away when the off-policy prediction "will a bump begin within ~0.5 s if I keep driving forward?" crosses its
# threshold.  The robot is a virtual Create in the `reality` domain (control.domain), the advisers learn the same
# question in the nominal simulation (sim.domain) on wander sessions in the same room; the arms are those of the
# prediction experiments (adviser=none: learning from scratch on the robot; frozen, prior, warm_start).
#   python -m transfer.app experiment=reflex_control adviser=prior reflex=bump seed=0
#   python -m transfer.app -m experiment=reflex_control adviser=none,frozen,prior,warm_start reflex=bump seed=0,1,2,3,4
#   python -m transfer.app -m experiment=reflex_control adviser=none reflex=none seed=0,1,2,3,4      # no reflex
#   python -m transfer.control.report SWEEP
defaults:
  - /sim/robot@sim.robot: create2
  - /sim/arena@sim.arena: box_room
  - /sim/behaviour@sim.behaviour: wander
  - /sim/domain@sim.domain: nominal
  - /sim/physics@sim.physics: default
  - /sim/domain@control.domain: reality
  - /sim/domain@ensemble_domain: randomized
  - /reflex@reflex: bump
  - override /learner: gtd

experiment:
  name: reflex_control
  family: reflex_control
  description: "a reflex on an off-policy bump prediction, sim-trained or learned on the robot, in an obstacle room"
  headline: [bump_fwd_33]
sim:
  behaviour:
    # turns end with probability p_end_turn per packet (geometric lengths); that step drives forward with mu =
    # p_end_turn, the largest importance ratio of the forward question (1 / p_end_turn: 20 here, 67 at wander's
    # default 0.015, where GTD's updates were too noisy to learn the question in 10 minutes)
    p_end_turn: 0.05
# The real GVFs (on the robot) and the advisers (in simulation) learn by OFF-POLICY TD(lambda) WITH IMPORTANCE SAMPLING:
# learner=gtd (gvf/learners/gtd.py) at beta = 0, where GTD(lambda)'s secondary weights w stay 0 and its update is
# theta += alpha delta e with the importance-sampled trace, no gradient correction.  Why not GTD(lambda) with beta > 0:
# against the true return of "drive forward from here" (8 held-apart seeds, 10 minutes of the `reality` robot each,
# benchmarks/results/reflex_offpolicy_error.md), beta = 0, lambda = 0.5 has the lowest NRMSE from minute 2 on (0.787
# [0.748, 0.826]); beta = 0.01 is as good within the intervals (0.830) and biased up (+0.04); beta = 0.05 is worse than
# predicting the mean (1.49, bias +0.28); beta = 0.2 diverges at lambda = 0.5 (71) and gives 2.0 at lambda = 0.9.
learner:
  algorithm: gtd
  form: cumulative
  lam: 0.5
  alpha: 0.1
  beta: 0.0
adviser:
  register: false
  learner:
    algorithm: gtd
    trace: accumulating
    form: cumulative
    lam: 0.5
    alpha: 0.1
    beta: 0.0
  # adviser=bank | safe: a bank over ROBOT hypotheses (the gap here is the robot, not the room), one adviser each,
  # trained in the nominal simulation with one setting changed, weighed online by how well each predicts the robot
  # (gvf.mixture.Hedge; off-policy: each target's loss weighted by the ratio of the trajectory that made it).  Fixed
  # on 2026-12-25 before any bank episode was run (issue 26, item 4), from what is known of the real Roombas, not
  # from the `reality` domain's settings:
  #   wheel speed gain (both wheels): the real Roombas ran 6-42 % faster than commanded (53-71 mm/s when told 50,
  #     their encoders, conf/calibrate/lightbump.yaml), so 1.0 (nominal), 1.2 and 1.4 span nominal to that end;
  #   light-bump gain: the sensors' sensitivity is unknown to within a factor, so x0.7, x1 and x1.4 of nominal
  #     (4300), symmetric on a log scale.
  #   3 x 3 = 9 advisers.  combine: AdaHedge (eta adaptive: the importance-weighted losses have no known scale, and it
  #   needs no rate), one weight per adviser (pool all: a single question), targets at the question's timescale
  #   (33 packets; the complete return would wait ~150 packets of driving forward, which the wander behaviour rarely
  #   gives).  safe: as the prediction experiments' (prior 0.99 on learning from scratch).
  bank:
    scenes:
      domain.wheels.speed_gain_*: [1.0, 1.2, 1.4]
      domain.light_bump.gain: [3010.0, 4300.0, 6020.0]
    combine: {eta: adaptive, pool: all, horizon: timescale}
control:
  duration_s: 600.0
  counterfactual: true
  # live (transfer.live): bumps are the behaviour's and the reflex's to handle; cliffs and wheel drops stop the session
  live_stop_on: [wheel_drop_left, wheel_drop_right, wheel_drop_caster, cliff_left, cliff_front_left, cliff_front_right,
                 cliff_right]
transfer:
  setting: reflex_control
  sim_duration_s: 1200.0
  sim_sessions: 1
  session_variation:    # what the seed varies in the advisers' session: the start pose
    - {path: arena.robot_start.yaw_deg, low: 0.0, high: 360.0}
  questions:
    # "will a bump begin within ~0.5 s (33 packets) if I keep driving forward?": the cumulant is 1 at a bump's first
    # packet (onset), the GVF the discounted count of onsets, gamma^(d - 1) for a bump d packets ahead
    - {name: bump_fwd, target: bump, timescales: [33], threshold: 0.5, onset: true, policy: forward}
  features:
    # each light-bump signal tile coded jointly with the bumper (bump): states in contact get features of their own.
    # The behaviour backs off every bump (rho = 0 on the next step), so no data says what driving on from contact
    # gives; under forward it gives no new onset (value ~0), and features of their own keep the contact states at
    # their initial value 0 instead of the approach states' (which would count each bump twice).
    signals:
      - {name: light_bump_left_signal, low: 0, high: 3000, single: false}
      - {name: light_bump_front_left_signal, low: 0, high: 3000, single: false}
      - {name: light_bump_center_left_signal, low: 0, high: 3000, single: false}
      - {name: light_bump_center_right_signal, low: 0, high: 3000, single: false}
      - {name: light_bump_front_right_signal, low: 0, high: 3000, single: false}
      - {name: light_bump_right_signal, low: 0, high: 3000, single: false}
      - {name: bump, tiles: 1}
    pairs:
      - [light_bump_left_signal, bump]
      - [light_bump_front_left_signal, bump]
      - [light_bump_center_left_signal, bump]
      - [light_bump_center_right_signal, bump]
      - [light_bump_front_right_signal, bump]
      - [light_bump_right_signal, bump]
      - [light_bump_left_signal, light_bump_front_left_signal]          # neighbours: the bearing of what is seen
      - [light_bump_front_left_signal, light_bump_center_left_signal]
      - [light_bump_center_left_signal, light_bump_center_right_signal]
      - [light_bump_center_right_signal, light_bump_front_right_signal]
      - [light_bump_front_right_signal, light_bump_right_signal]
    tilings: 4
    tiles: 8
    history: 0
plot:
  gvfs: [bump_fwd_33]
