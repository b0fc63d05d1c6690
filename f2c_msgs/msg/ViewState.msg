# A view reading no standard message fits (binary contacts, a traffic junction's state, ...).
std_msgs/Header header   # stamp: the tick the reading belongs to; frame_id: the view name
string[] names           # label of each value (may be empty)
float32[] data           # the view's values
