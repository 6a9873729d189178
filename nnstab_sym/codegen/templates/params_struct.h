typedef struct {
@{param_fields}
} nnstab_params;

void nnstab_params_default(nnstab_params *P);
void nnstab_params_p(const nnstab_params *P, double p[NNSTAB_NP]);
void nnstab_params_pc(const nnstab_params *P, double pc[NNSTAB_NPC]);
