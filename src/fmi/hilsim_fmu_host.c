/* hilsim-fmu-host: the process an imported FMU's binary runs in, spawned
 * and supervised by hilsim (src/fmi/hs_fmu_host.h). Not for running by
 * hand. */
#include "hs_fmu_host.h"

int main(int argc, char **argv)
{
	return hs_fmu_host_main(argc, argv);
}
