/* The web view's files, embedded at build time (hs_web_assets.S.in). */
#ifndef HS_WEB_ASSETS_H
#define HS_WEB_ASSETS_H

#include <stddef.h>

extern const char hs_web_asset_index[], hs_web_asset_index_end[];
extern const char hs_web_asset_app[], hs_web_asset_app_end[];
extern const char hs_web_asset_uplot[], hs_web_asset_uplot_end[];
extern const char hs_web_asset_uplot_css[], hs_web_asset_uplot_css_end[];

static inline size_t hs_web_asset_index_len(void)
{
	return (size_t)(hs_web_asset_index_end - hs_web_asset_index);
}
static inline size_t hs_web_asset_app_len(void)
{
	return (size_t)(hs_web_asset_app_end - hs_web_asset_app);
}
static inline size_t hs_web_asset_uplot_len(void)
{
	return (size_t)(hs_web_asset_uplot_end - hs_web_asset_uplot);
}
static inline size_t hs_web_asset_uplot_css_len(void)
{
	return (size_t)(hs_web_asset_uplot_css_end - hs_web_asset_uplot_css);
}

#endif
