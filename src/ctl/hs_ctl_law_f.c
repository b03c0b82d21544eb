/* The control law in single-precision float: hs_ctlf_* (see hilsim/ctl.h). */
#define HS_CTL_FLOAT
#include "hs_ctl_law.c"
