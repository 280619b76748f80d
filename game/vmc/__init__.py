"""wipnav in the VMC chain (docs/vmc.md): stream the character to any VMC Marionette, and take any
VMC Performer (a webcam or VR tracker) as the sensor.

The VMC protocol (protocol.vmc.info, MIT) is OSC over UDP: a *Performer* sends every humanoid bone
of its avatar each frame to a *Marionette*, commonly on port 39539. Bones carry Unity's
HumanBodyBones names and local rotations relative to the VRM T-pose, in Unity's left-handed axes.

Modules:
    bones      bone names and the Unity hierarchy; the one place axes change (wipnav <-> Unity);
               a character's bone rig (its joints as HumanBodyBones, relative to the T-pose) and
               the humanoid that turns received bones into the 15 sensor joints
    osc        VMC messages and bundles (python-osc's message templates, python-osc's parser);
               VmcDecoder groups datagrams into frames and counts what it has to skip
    humanoid   the humanoid between bones and the 15 sensor joints: FK of received bones; the
               user's humanoid a recording is played with
    address    [HOST:]PORT arguments
    sender     VmcSender (a UDP socket that says once when it cannot send) and the character's
               bundle of one tick
    performer  a recording played as a Performer (`wipnav vmc-send`)
    source     VmcSource, the `vmc:[HOST:]PORT` sensor source (a Marionette)

systems/vmc.py holds VmcOutSystem (the "output" stage: the character's bundle every tick).
"""
