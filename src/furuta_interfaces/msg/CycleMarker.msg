# Start and end of one evaluation window of a test cycle (sections 3.2.1, 3.2.2).
# The bench publishes START when the cycle's reference begins and END when it ends; the scorer
# evaluates Q (eq. 3.20) over the samples whose stamps lie between a START and its END.
uint8 START=0
uint8 END=1
std_msgs/Header header
uint8 event          # START or END
string cycle         # "zero", "step" or "chirp"
string scheme        # friction model active during the window (furuta_friction.MODEL_NAMES)
uint32 repeat        # 0-based index of the repeat of this cycle and scheme
float64 duration_s   # nominal length of the window [s]
