void nnstab_params_default(nnstab_params *P) {
  if (!P) return;
@{param_defaults}
}

void nnstab_params_p(const nnstab_params *P, double p[NNSTAB_NP]) {
  if (!P || !p) return;
@{param_to_p}
}

void nnstab_params_pc(const nnstab_params *P, double pc[NNSTAB_NPC]) {
  if (!P || !pc) return;
@{param_to_pc}
}
