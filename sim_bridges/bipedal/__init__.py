"""BipedalWalker-v3 (gymnasium, Box2D): the multi-view / missing-view wrappers (:mod:`.env`), the batched
policy-stage VecEnv (:mod:`.vec_env`) and the ROS 2 simulator node ``f2c-sim`` (:mod:`.node`)."""
