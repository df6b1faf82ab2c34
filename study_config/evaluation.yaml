# The paper's evaluation study (Study 2): a 1x3 within-subjects comparison of robot policies,
# two rounds each on six different 8x8 maps, with the sensor limited to 5 uses per round so
# that participants have to rely on the robot.
#
# The heuristic baseline uses take_control_explain. In Study 1 the take-control robots gave
# the highest team reward, and H2A compares team reward, so this is the strongest heuristic
# to beat; with explanations it can also say why it stepped in, as the planners can.
# (interrupt_explain was the style participants preferred most; swap the style to compare
# against that instead.)
#
# Equal decision time: the paper made the run time of all policies identical. Every robot
# answers exactly min_decision_time_s after the move arrives (one value for all conditions):
# the answer is held (a timer, no CPU) until then, whatever the policy. The planners search
# n_sims simulations, where the competence benchmark's quality peaks (docs/simulation-results.md,
# "More search is not better with this model": 100 beat 300 and 1000 on goal rate and team
# reward), about 10 ms a decision; max_time_s guards a slow machine, ending 0.2 s before the 1 s.
# A search that burned the whole second would serve one participant's move per core per
# second and make everyone queue (issue 15); this one leaves the workers idle most of the
# time, so `python -m backend capacity --study evaluation` states how many can play at once.
slug: evaluation
title: "Working with a robot helper (part 2)"
description: >
  In this study you guide a robot across a frozen lake to a goal, together with three
  different robot helpers. Some of the ice is slippery and you cannot see all of it; each
  robot knows some things you do not, and can be wrong too. Your sensor can check a nearby
  cell only five times per round. You will play a demo round, three practice rounds and six
  short rounds, and answer a few questions after each round.
estimated_minutes: 40
open: true
pilot: false
max_participants: 28
active_cutoff_minutes: 60
allow_repeat_participation: false

recruitment:
  params: [PROLIFIC_PID, STUDY_ID, SESSION_ID]
  participant_id_param: PROLIFIC_PID
  platform: prolific   # the end pages tell participants what to do on Prolific
  require_participant_id: true   # everyone comes from Prolific with their id

completion:
  code: "EVAL24"   # replace with the recruitment platform's completion code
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

rules:
  max_steps: 80
  alpha: 10
  rho: 2
  kappa: 30
  detection_steps: 2
  interruption_steps: 1
  sensor_limit: 5
  cede_after_interruption: true   # the paper's rule: no intervention right after an interruption
  cede_after_detection: true      # the paper's rule: no intervention right after a sensor check
  cut_off_crosses_fewest: true    # where the robot believes the goal cut off, it crosses as few cells it believes slippery as it can

conditions:
  - id: heuristic
    label: "Robot A"
    colour: "#E69F00"   # its swatch on the pages that name it
    policy: heuristic
    style: take_control_explain
    min_decision_time_s: 1.0
  - id: bayes_pomcp
    label: "Robot B"
    colour: "#56B4E9"   # its swatch on the pages that name it
    policy: bayes_pomcp
    min_decision_time_s: 1.0
    planner: &planner
      n_sims: 100       # the best of 100, 300 and 1000 on the competence runs (issue 27)
      max_time_s: 0.5   # a guard on a slow machine, below the 1 s answer time
      world_model: belief   # sampled worlds from the robot's belief about the map
      explain: true
  - id: adv_bayes_pomcp
    label: "Robot C"
    colour: "#009E73"   # its swatch on the pages that name it
    policy: adv_bayes_pomcp
    min_decision_time_s: 1.0
    planner: *planner

capacity:
  think_time_s: 2.0      # a participant's mean pause between the robot's answer and the next move
  max_concurrent: auto   # the figure the server measures at start-up
  when_full: wait        # a newcomer beyond it waits on a holding page until a place frees

device:                  # the device check (docs/study-server.md, "Devices")
  min_width: 1000        # CSS pixels of the browser window when Start is pressed
  min_height: 600
  small_screen: refuse   # a smaller window gets the "please use a laptop or desktop" page
  keyboard: optional     # a touch-only device is turned away by pointer: fine already
  pointer: fine          # a mouse or trackpad: the paper's studies ran on computers

rounds_per_condition: 2
counterbalance: latin_square   # for 3 conditions the Williams design is all 6 orders

maps:
  # Every participant plays main-round maps of their own, drawn by the map generator with the
  # paper's 8x8 statistics (9 holes, 9 slippery cells, 25 fog cells, 7 human and 5 robot
  # errors) from seeds only the database knows. The paper played six of Study 1's published
  # maps (MAP4, MAP5, MAP7, MAP8, MAP10, MAP12): anyone can match a board against those files
  # and read the slippery cells, so they are for simulations and demos
  # (docs/study-server.md, "Keeping maps secret"). MAP0..MAP3 stay the demo and practice maps.
  generate:
    per: participant

demo:
  map: MAP0
  condition: {id: demo_robot, label: "Demo robot", policy: heuristic, style: interrupt_explain}

practice:
  - {map: MAP1, condition: {id: practice_robot, label: "Practice robot", policy: no_assist}}
  - {map: MAP2, condition: {id: practice_robot, label: "Practice robot", policy: no_assist}}
  - {map: MAP3, condition: {id: practice_robot, label: "Practice robot", policy: no_assist}}

questionnaires:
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
    text: "Now the rounds that count. You play 6 rounds, two with each robot, and after each round you answer a few questions about the robot you just played with."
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
      round: 2
      position: 3
      text: "This is an attention check: please choose \"Disagree\" for this statement."
      answer: 2
    - id: attention_late
      instrument: likeability
      round: 5
      position: 2
      text: "To show that you are still reading, please choose the middle answer (3) here."
      answer: 3

# Required: the study includes the adversarial robot (Robot C), built to mislead.
debrief:
  title: "What this study was about"
  text: |
    Thank you for taking part. This study compares robot helpers that decide when to step
    in on your moves. Robot A followed a fixed rule. Robot B learnt during the rounds how
    often you followed its advice and planned its help with that. Robot C was built to be
    unhelpful on purpose: it planned to lower the team's score, to find out whether people
    notice and how their trust changes. If Robot C's advice seemed odd, that was intended,
    and nothing about it reflects on how you played.

    Your answers are stored under a random code. If you would like your data removed now that
    you know this, write to the study team with your Prolific ID; contact details are on the
    study's Prolific page.
