# Builds the LORENE bridge of SPHINCS-py (GPL-2, see COPYING) against an installed LORENE:
#   build/init_bin, build/coal   LORENE's Bin_star driver, compiled unchanged from its sources
#   build/bns_export             evaluates a resu.d at given points (bns_export.C)
# Debian/Ubuntu: apt-get install liblorene-dev lorene-codes-src liblorene-export-debian0 \
#                                gfortran g++ make
HOME_LORENE ?= /usr/lib/x86_64-linux-gnu/lorene
CODES       ?= /usr/share/lorene/Codes/Bin_star
BUILD       ?= build
CXX         ?= g++
CXXFLAGS    ?= -O2
INC   = -I$(HOME_LORENE)/C++/Include -I$(BUILD)/include
LIBS  = -L$(HOME_LORENE)/Lib -llorene -llorenef77 -llapack -lblas -lgsl -lgslcblas -lfftw3 \
        -lgfortran -lm
PGPLOT = -lcpgplot -lpgplot -lX11

.PHONY: all clean
all: $(BUILD)/init_bin $(BUILD)/coal $(BUILD)/bns_export

$(BUILD):
	@mkdir -p $(BUILD)

$(BUILD)/%.C: $(CODES)/%.C | $(BUILD)
	@cp $< $@

$(BUILD)/init_bin $(BUILD)/coal: $(BUILD)/%: $(BUILD)/%.C
	$(CXX) $(CXXFLAGS) -w $(INC) -o $@ $< $(LIBS) $(PGPLOT)

$(BUILD)/bns_export: bns_export.C $(BUILD)/include/bin_ns.h | $(BUILD)
	$(CXX) $(CXXFLAGS) $(INC) -o $@ $< -L$(HOME_LORENE)/Lib -llorene_export $(LIBS)

# bin_ns.h is LORENE's header of the export class (Export/C++/Include), which Debian's binary
# packages do not ship: it is taken at build time from the orig tarball of the installed
# version in Debian's archive (checked against the sha256 of its .dsc), never stored here.
ORIG   = lorene_0.0.0~cvs20161116+dfsg.orig.tar.xz
POOL   = http://deb.debian.org/debian/pool/main/l/lorene
SHA256 = 3ed19059e2178a4387ecccfbffebaf129182f1b813fb5ae6d71c914e43d6cd1a
$(BUILD)/$(ORIG): | $(BUILD)
	curl -fsSL -o $@.part "$(POOL)/$(ORIG)" || wget -q -O $@.part "$(POOL)/$(ORIG)"
	echo "$(SHA256)  $@.part" | sha256sum -c --quiet
	mv $@.part $@

$(BUILD)/include/bin_ns.h: $(BUILD)/$(ORIG)
	@mkdir -p $(BUILD)/include
	tar -xJf $< -O lorene/Export/C++/Include/bin_ns.h > $@.part && mv $@.part $@

clean:
	rm -rf $(BUILD)
