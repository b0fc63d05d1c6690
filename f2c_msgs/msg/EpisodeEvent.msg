# Episode boundary, published by the simulator on /f2c/sim/episode.
uint8 START=0
uint8 END=1
std_msgs/Header header   # stamp: sim time of the event
uint8 kind               # START or END
uint32 episode           # episode index (0, 1, ...)
float64 episode_return   # END: the episode's return; START: 0
uint32 steps             # END: the episode's length in steps; START: 0
