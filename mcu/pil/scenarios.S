/* The scenario files the image runs, linked in as text (NUL-terminated): the same files hexsim reads. */
    .section .rodata.scenarios, "a"
    .global g_scn_track30
g_scn_track30:
    .incbin "host-sim/scenarios/track30.scn"
    .byte 0
