/* The sizes of the public structs, for bindings that mirror their layout
 * (see hilsim/abi.h). */
#include <string.h>

#include "hilsim/abi.h"
#include "hilsim/campaign_run.h"
#include "hilsim/dbc.h"
#include "hilsim/ident.h"
#include "hilsim/session.h"
#include "hs_abi_fields.h"

size_t hs_struct_size(const char *name)
{
#define HS_SIZE(T)                                                                                 \
	if (!strcmp(name, #T))                                                                     \
	return sizeof(T)
	HS_SIZE(hs_motor_params);
	HS_SIZE(hs_axis_sample);
	HS_SIZE(hs_axis_sensor);
	HS_SIZE(hs_axis_counters);
	HS_SIZE(hs_trace_row);
	HS_SIZE(hs_err);
	HS_SIZE(hs_fault);
	HS_SIZE(hs_fault_stats);
	HS_SIZE(hs_hil_counts);
	HS_SIZE(hs_assert_result);
	HS_SIZE(hs_run_counts);
	HS_SIZE(hs_scenario);
	HS_SIZE(hs_scenario_opts);
	HS_SIZE(hs_scenario_result);
	HS_SIZE(hs_host_timing);
	HS_SIZE(hs_session_cfg);
	HS_SIZE(hs_log);
	HS_SIZE(hs_log_opts);
	HS_SIZE(hs_estimate);
	HS_SIZE(hs_ident_opts);
	HS_SIZE(hs_ident_result);
	HS_SIZE(hs_dbc);
	HS_SIZE(hs_manifest);
	HS_SIZE(hs_campaign_progress);
	HS_SIZE(hs_campaign_opts);
	HS_SIZE(hs_campaign_outcome);
#undef HS_SIZE
	return 0;
}

size_t hs_struct_field(const char *strct, const char *field, size_t *size)
{
	for (size_t k = 0; k < hs_abi_n_fields; k++)
		if (!strcmp(hs_abi_fields[k].strct, strct) &&
		    !strcmp(hs_abi_fields[k].field, field)) {
			if (size)
				*size = hs_abi_fields[k].size;
			return hs_abi_fields[k].offset;
		}
	if (size)
		*size = 0;
	return (size_t)-1;
}
