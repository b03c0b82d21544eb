/* A test plugin that exports no hs_ecu_plugin_v1: must be refused. */
int not_an_ecu(void);
int not_an_ecu(void)
{
	return 0;
}
