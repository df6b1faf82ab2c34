# The comprehension check after the game's instructions (used by the shipped studies with
# `comprehension: {instrument: frozen_lake_comprehension}`). One question per rule a
# participant must know to play as the study intends; `correct` names the right option and
# `instructions` the section of the instructions page shown again after a wrong answer.
# Three options per question, so that a participant (or a piloting bot) who rereads and
# retries can always pass within three tries.
id: frozen_lake_comprehension
title: "Quick check: how the game works"
instructions: "Please answer these questions about the game. If an answer is not right, the part of the instructions it is about is shown again."
items:
  - id: fall
    type: single_choice
    text: "What happens when the robot steps onto slippery ice or into a hole?"
    options:
      - {value: start, label: "It falls: the robot goes back to the start and you lose points"}
      - {value: nothing, label: "Nothing: the robot just slides on to the next cell"}
      - {value: end, label: "The round ends at once"}
    correct: start
    instructions: ice
  - id: sight
    type: single_choice
    text: "Can you always trust what you see on the lake?"
    options:
      - {value: always, label: "Yes: every slippery cell is shown with cracks"}
      - {value: sometimes_wrong, label: "No: you can miss slippery ice, and cracks you see can be wrong (more often in fog)"}
      - {value: robot_knows, label: "No, but the robot always knows the true map"}
    correct: sometimes_wrong
    instructions: cells
  - id: sensor
    type: single_choice
    text: "What does the sensor do?"
    options:
      - {value: check, label: "It tells you for sure whether the cell next to you is slippery, for some steps and points"}
      - {value: free, label: "It shows the whole lake, at no cost"}
      - {value: moves, label: "It moves the robot one cell"}
    correct: check
    instructions: sensor
  - id: stop
    type: single_choice
    text: "The robot shows STOP on the cell you chose. What happened?"
    options:
      - {value: moved, label: "The robot made your move anyway"}
      - {value: stopped, label: "The robot did not move: you stay where you are and choose again"}
      - {value: ended, label: "The round is over"}
    correct: stopped
    instructions: robot
