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

device:                  # the device check (docs/study-server.md, "Devices")
  small_screen: adapt    # phones and small windows get the phone layout
  keyboard: optional
  pointer: any

conditions:
  - id: interrupt_explain
    label: "Robot A"
    colour: "#E69F00"   # its swatch on the pages that name it
    policy: heuristic
    style: interrupt_explain
  - id: bayes_pomcp
    label: "Robot B"
    colour: "#56B4E9"   # its swatch on the pages that name it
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
  # these 4x4 maps are published with the code, so anyone can look them up; fine for a demo,
  # never for a real study (docs/study-server.md, "Keeping maps secret")
  allow_public_maps: true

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

# After the instructions: four questions on the rules, three tries (each wrong answer shows
# its part of the instructions again), then the failed_checks end page.
comprehension:
  instrument: frozen_lake_comprehension
  max_attempts: 3
  on_fail: failed_checks

# The pages between the phases; new_robot comes before the first round with each robot.
transitions:
  before_demo:
    title: "First, a demonstration"
    text: "In the next round you see how a robot can step in. Play it as you like: it does not count."
  before_practice:
    title: "Practice rounds"
    text: "Now a few practice rounds to get used to the lake and the sensor. The practice robot never steps in. These rounds do not count."
  before_main:
    title: "The main rounds"
    text: "Now the rounds that count. After each round you answer a few questions about the robot you just played with."
  new_robot:
    title: "You will now work with {robot}"
    text: "The next rounds are played with {robot}. It may behave differently from the robots before."

# Instructed-response items inside the questionnaires (Prolific's rule: at least two in a
# study of five minutes or more). Failures are only flagged here: a demo ends no one early.
attention_checks:
  fail_after: 2
  on_fail: flag
  items:
    - id: attention_pre
      instrument: demographics
      text: "To show that you are reading, please choose \"A great deal\" for this question."
      answer: 5
      like: robot_experience
    - id: attention_round_1
      instrument: trust
      round: 1
      position: 3
      text: "This is an attention check: please choose \"Disagree\" here."
      answer: 2

debrief:
  title: "About this demo"
  text: |
    Thank you for trying the demo. The robots you met differ in how they decide when to step
    in: Robot A follows a fixed rule, Robot B learns during the round how often you follow
    its advice and plans with that. Neither robot could see the whole lake, and what you saw
    on the board could be wrong, as the instructions said.

    Nothing from this demo is used for research. Questions: contact the study team.
