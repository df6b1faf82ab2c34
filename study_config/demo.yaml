# A short demo of the whole participant flow on the 4x4 maps: two robots, one round each.
# `make run` serves it; nothing here is a real experiment.
slug: demo
title: "Robot helper study (demo)"
description: >
  Guide a robot across a frozen lake to the goal. Some ice is slippery and you cannot see all
  of it; the robot knows some things you do not (and can be wrong too). This demo takes about
  ten minutes.
estimated_minutes: 10
open: true
pilot: false
max_participants: null
active_cutoff_minutes: 60
allow_repeat_participation: false

recruitment:
  params: [PROLIFIC_PID, STUDY_ID, SESSION_ID]
  participant_id_param: PROLIFIC_PID
  platform: link   # a plain link: the end pages need nothing done elsewhere

completion:
  code: "DEMO2024"
  redirect_url: null

consent:
  text: |
    This is a demonstration of a research study on how people work with robot helpers.
    You will play a few short rounds of a grid game and answer a few questions. Your answers
    and moves are stored without your name. You can stop at any time ("Stop and withdraw" at
    the bottom of every page).

    By continuing you confirm that you are at least 18 years old and agree to take part.

rules:
  max_steps: 50        # the paper's budget for 4x4 maps
  alpha: 10
  rho: 2
  kappa: 30
  sensor_limit: 3
  cede_after_interruption: true   # the paper's rule: no intervention right after an interruption
  cede_after_detection: true      # the paper's rule: no intervention right after a sensor check
  cut_off_crosses_fewest: true    # where the robot believes the goal cut off, it crosses as few cells it believes slippery as it can

conditions:
  - id: interrupt_explain
    label: "Robot A"
    policy: heuristic
    style: interrupt_explain
  - id: bayes_pomcp
    label: "Robot B"
    policy: bayes_pomcp
    planner:
      n_sims: 100
      max_time_s: 0.5
      world_model: belief   # sampled worlds from the robot's belief about the map
      explain: true

rounds_per_condition: 1
counterbalance: latin_square
maps:
  pool: [SMALL3, SMALL4]
  assignment: random
  allow_reuse: false

demo:
  map: SMALL1
  condition:            # inline: shows what an intervention looks like before any real robot
    id: demo_robot
    label: "Demo robot"
    policy: heuristic
    style: interrupt_explain

practice:
  - map: SMALL2
    condition: {id: practice_robot, label: "Practice robot", policy: no_assist}

questionnaires:
  pre_study: [demographics]
  post_round: [trust]
  post_study_ranking: true
