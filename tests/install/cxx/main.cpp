// A C++17 program built with find_package(hilsim): the re30-48v preset at
// full duty from rest for 0.3 s. Its no-load speed from the datasheet is
// 8490 rpm (docs/plant.md); after 0.3 s (about 40 mechanical time
// constants) the motor is there to within 0.5 %.
#include <cmath>
#include <cstdio>

#include <hilsim/config.h>
#include <hilsim/ecu.h>
#include <hilsim/hil.h>
#include <hilsim/plant.h>
#include <hilsim/units.h>

int main()
{
	hs_motor_params mp;
	hs_err err;
	if (hs_motor_load("re30-48v", &mp, &err) != HS_OK) {
		std::fprintf(stderr, "%s\n", err.msg);
		return 1;
	}
	hs_plant *p = nullptr;
	if (hs_plant_new(1, &p, &err) != HS_OK ||
	    hs_plant_configure(p, 0, &mp, HS_SOLVER_ZOH, 1e-4, false, &err) != HS_OK) {
		std::fprintf(stderr, "%s\n", err.msg);
		return 1;
	}
	const double duty = 1.0, load = 0.0;
	for (int k = 0; k < 3000; k++)
		hs_plant_step(p, &duty, &load, nullptr);
	hs_axis_sensor s;
	hs_plant_sensor(p, 0, &s);
	hs_plant_free(p);
	const double rpm = s.omega_rad_s * HS_RPM_PER_RAD_S;
	if (std::fabs(rpm - 8490.0) > 0.005 * 8490.0) {
		std::fprintf(stderr, "consumer_cxx: %.1f rpm, datasheet 8490\n", rpm);
		return 1;
	}
	std::printf("consumer_cxx: ok, %.1f rpm\n", rpm);
	return 0;
}
