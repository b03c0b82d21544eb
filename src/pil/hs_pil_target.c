/* The PIL part's emulated target (hilsim/target.h): [ecu] kind = pil, the
 * STM32F405 firmware in QEMU on its link UART. */
#include "hilsim/pil.h"

static hs_status params(const hs_target_run *run, hs_ecu_params *out, hs_err *err)
{
	return hs_pil_params(run->setpoint, run->args, run->duration_s, run->time_scale, out, err);
}

static hs_status pil_check(const hs_target_run *run, hs_err *err)
{
	hs_ecu_params p;
	return params(run, &p, err);
}

static hs_status pil_open(const hs_target_run *run, const hs_endpoint_opts *eo, hs_endpoint **out,
			  hs_err *err)
{
	hs_pil_cfg pc = {
	    .firmware = run->firmware, .dir = run->dir, .rt_priority = run->rt_priority};
	hs_status st = params(run, &pc.params, err);
	pc.params.pace = run->lockstep ? HS_ECU_PACE_LOCKSTEP : HS_ECU_PACE_FREE;
	hs_pil *pil;
	return st ? st : hs_pil_endpoint_open(&pc, eo, out, &pil, err);
}

static const hs_target_kind pil_kind = {
    .name = "pil",
    .what = "the PIL firmware in QEMU",
    .default_firmware = hs_pil_default_firmware,
    .needs_telemetry = hs_pil_needs_telemetry,
    .check = pil_check,
    .open = pil_open,
};

hs_status hs_pil_register(void)
{
	return hs_target_register(&pil_kind);
}
