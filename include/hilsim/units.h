/* The one place for pi and the unit conversions used at the edges
 * (config, CLI, reports). Inside, everything is SI. */
#ifndef HILSIM_UNITS_H
#define HILSIM_UNITS_H

#define HS_PI            3.14159265358979323846264338327950288
#define HS_TWO_PI        (2.0 * HS_PI)
#define HS_RPM_PER_RAD_S (60.0 / HS_TWO_PI) /* rad/s -> rpm */
#define HS_RAD_S_PER_RPM (HS_TWO_PI / 60.0) /* rpm -> rad/s */

#endif
