# The fused belief of the MV-SSM at one tick (precision-weighted fusion of the per-view posteriors and the
# transition prior, paper Eq. 11), published by f2c-belief on /f2c/belief.
std_msgs/Header header   # stamp: the tick (sim time); frame_id: the scenario name
uint64 tick              # tick index since the belief node started (0, 1, ...)
uint32 episode           # episode index the tick belongs to
float32[] mean           # belief mean, latent_dim floats
float64[] variance       # diagonal belief variance, latent_dim doubles (exact: log of it gives the
                         # filter's float32 log-variance back, as the policy reads it)
string[] views           # the scenario's view names, in its order
bool[] fused             # fused[i]: views[i] arrived within the window and was fused at this tick
