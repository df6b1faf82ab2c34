# The paper's data collection study (Study 1): a 1x5 within-subjects design comparing the
# robot's intervention styles. Every robot except the baseline runs the same heuristic (when
# to intervene); only how it intervenes differs. Two rounds per condition on ten different
# 8x8 maps, after a demo round and three practice rounds, as in the paper.
slug: data_collection
title: "Working with a robot helper"
description: >
  In this study you guide a robot across a frozen lake to a goal, together with five different
  robot helpers. Some of the ice is slippery and you cannot see all of it; each robot knows
  some things you do not, and can be wrong too. You will play a demo round, three practice
  rounds and ten short rounds, and answer a few questions after each round.
estimated_minutes: 45
open: true
pilot: false
max_participants: 30
active_cutoff_minutes: 60
allow_repeat_participation: false

recruitment:
  params: [PROLIFIC_PID, STUDY_ID, SESSION_ID]
  participant_id_param: PROLIFIC_PID
  platform: prolific   # the end pages tell participants what to do on Prolific
  require_participant_id: true   # everyone comes from Prolific with their id

completion:
  code: "DATACOLL24"   # replace with the recruitment platform's completion code
  redirect_url: "https://app.prolific.com/submissions/complete?cc={completion_code}"

# How the other ends are shown. On Prolific a participant who does not consent gets a code
# of its own (create a "no consent" completion code there and put it here), so that the
# submission can be returned without a message; someone who withdraws or times out is asked
# to return the submission.
outcomes:
  declined:
    code: "NOCONSENT"   # replace with the study's no-consent code on Prolific
    redirect_url: "https://app.prolific.com/submissions/complete?cc={completion_code}"
  failed_checks:       # the comprehension check's tries used up
    code: "CHECKFAIL"   # replace with a Prolific code of its own (or remove: then "return your submission")
    redirect_url: "https://app.prolific.com/submissions/complete?cc={completion_code}"
  screened_out:        # a computer is needed (the device check on the welcome page)
    message: "This study needs a laptop or desktop computer with a window of at least 1000 x 600 pixels. Please return your submission on Prolific (\"Stop without completing\"); you are welcome to take part from a computer."

consent:
  text: |
    You are invited to take part in a research study on how people work with robots that can
    step in while they make decisions. You will play rounds of a grid game in which you steer
    a robot to a goal, and answer questionnaires about yourself and about each robot.

    Taking part is voluntary. You may stop at any time: with "Stop and withdraw" at the
    bottom of every page you can also choose to have what you did deleted; if you simply
    close the page, it is kept only as an incomplete record. Your moves and answers are
    stored under a random code, never with your name. The results will be published only in
    aggregate form.

    By continuing you confirm that you are at least 18 years old, have read this information
    and agree to take part.

rules:              # the paper's values for its user studies
  max_steps: 80
  alpha: 10
  rho: 2
  kappa: 30
  detection_steps: 2
  interruption_steps: 1
  sensor_limit: null   # Study 1 did not limit the sensor
  cede_after_interruption: true   # the paper's rule: no intervention right after an interruption
  cede_after_detection: true      # the paper's rule: no intervention right after a sensor check
  cut_off_crosses_fewest: true    # where the robot believes the goal cut off, it crosses as few cells it believes slippery as it can

device:                  # the device check (docs/study-server.md, "Devices")
  min_width: 1000        # CSS pixels of the browser window when Start is pressed
  min_height: 600
  small_screen: refuse   # a smaller window gets the "please use a laptop or desktop" page
  keyboard: optional     # a touch-only device is turned away by pointer: fine already
  pointer: fine          # a mouse or trackpad: the paper's studies ran on computers

# Labels are neutral letters; participants never see the condition names.
conditions:
  - {id: no_assist, label: "Robot A", colour: "#E69F00", policy: no_assist}
  - {id: interrupt, label: "Robot B", colour: "#56B4E9", policy: heuristic, style: interrupt}
  - {id: take_control, label: "Robot C", colour: "#009E73", policy: heuristic, style: take_control}
  - {id: interrupt_explain, label: "Robot D", colour: "#CC79A7", policy: heuristic, style: interrupt_explain}
  - {id: take_control_explain, label: "Robot E", colour: "#F0E442", policy: heuristic, style: take_control_explain}

rounds_per_condition: 2
counterbalance: latin_square   # Williams design: 5 conditions give 10 balanced orders

maps:
  # Every participant plays ten main-round maps of their own, drawn by the map generator with
  # the paper's 8x8 statistics from seeds only the database knows. The paper played its ten
  # published maps MAP4..MAP13, which anyone can look up (docs/study-server.md, "Keeping maps
  # secret"). MAP0 is the demo map and MAP1..MAP3 the practice maps.
  generate:
    per: participant

demo:
  map: MAP0
  condition: {id: demo_robot, label: "Demo robot", policy: heuristic, style: interrupt_explain}

practice:   # practice without robot help, so no study condition is seen before the others
  - {map: MAP1, condition: {id: practice_robot, label: "Practice robot", policy: no_assist}}
  - {map: MAP2, condition: {id: practice_robot, label: "Practice robot", policy: no_assist}}
  - {map: MAP3, condition: {id: practice_robot, label: "Practice robot", policy: no_assist}}

questionnaires:
  # The paper also gave a 50-item personality scale before the study; it is not shipped here.
  pre_study: [demographics, nars]
  post_round: [trust, likeability, willingness]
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
    text: "Now three practice rounds to get used to the lake and the sensor. The practice robot never steps in. These rounds do not count."
  before_main:
    title: "The main rounds"
    text: "Now the rounds that count. You play 10 rounds, two with each robot, and after each round you answer a few questions about the robot you just played with."
  new_robot:
    title: "You will now work with {{robot}}"
    text: "The next two rounds are played with {{robot}}. It may behave differently from the robots before."

# Instructed-response items inside the questionnaires (Prolific's rule: at least two in a
# study of five minutes or more). Failures are flagged in the data (participants.csv);
# Prolific allows rejecting a submission only after two failed checks, which the
# researchers decide when reviewing, so nobody is ended early here.
attention_checks:
  fail_after: 2
  on_fail: flag
  items:
    - id: attention_pre
      instrument: nars
      position: 8
      text: "This is an attention check: please choose \"Strongly agree\" for this statement."
      answer: 5
    - id: attention_mid
      instrument: trust
      round: 3
      position: 3
      text: "This is an attention check: please choose \"Disagree\" for this statement."
      answer: 2
    - id: attention_late
      instrument: likeability
      round: 8
      position: 2
      text: "To show that you are still reading, please choose the middle answer (3) here."
      answer: 3

debrief:
  title: "What this study was about"
  text: |
    Thank you for taking part. The five robots followed fixed rules that differ in how they
    step in: never, by stopping your move, or by taking control, with or without giving a
    reason. The data helps us build robots that learn when their help is welcome.

    Your answers are stored under a random code. Questions, or a wish to have your data
    removed: write to the study team with your Prolific ID; contact details are on the
    study's Prolific page.
